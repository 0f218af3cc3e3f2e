// The only translation unit that includes OpenVDB (each one costs about two minutes to compile).

#include "render/surface/surface.h"

#include <openvdb/math/Stencils.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetRebuild.h>
#include <openvdb/tools/LevelSetTracker.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/Morphology.h>
#include <openvdb/tools/ParticlesToLevelSet.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <mutex>
#include <numbers>
#include <sstream>

#include <Eigen/Geometry>

#include "common/errors.h"
#include "render/surface/averaged.h"
#include "render/surface/leaf_bins.h"
#include "render/surface/leaf_window.h"
#include "render/surface/mesher.h"
#include "render/surface/poly6.h"
#include "render/surface/tagging.h"

namespace sluice::surface {
namespace {

using GridT = openvdb::FloatGrid;
using detail::LeafWindow;
using detail::neighbourLeaves;

/// Narrow-band half width in voxels: OpenVDB's default, wide enough for the WENO5
/// reinitialisation stencils and for one-voxel moves of the surface between re-trackings (2 was
/// measured: 10% faster, sphere volume error 3% -> 4.5%).
constexpr double kHalfWidth = 3.0;

/// Dilation of the smoothing chain, in particle spacings: closes creases narrower than one
/// spacing; gaps between drops wider than that stay open.
constexpr double kDilationRatio = 0.5;

/// Radius added to a spray drop's volume-equivalent sphere, in voxels: the marching-cubes
/// polyhedron of a sphere of radius 1.24 voxels (0.62 dp at the default voxel) lies inside it and
/// encloses only 0.43 of its volume; + 1/4 voxel brings the drop's mesh to 0.98 dp^3 (+0.2: 0.85,
/// +0.3: 1.13; voxel_ratio 0.25: 1.15 dp^3).
constexpr double kDropMeshAllowance = 0.25;

/// Reinitialisation iterations run once after rasterising (see reconstructSurface), and after
/// every later move of the surface. OpenVDB's default is 3 per move; 2 keeps the box and sphere
/// volumes within 1% and a lone drop's radius within 0.02 spacings of it for 25% less time; 1 is
/// faster again but leaves splashes rough (nearly twice the triangles).
constexpr int kInitialNormalizations = 2;
constexpr int kTrackNormalizations = 2;

/// Largest surface move between two re-trackings of the band, in voxels. LevelSetFilter::offset
/// moves half a voxel at a time; one voxel changes the test volumes by under 0.5% at these
/// distances (< 2 voxels) for half the re-trackings.
constexpr double kMaxOffsetStepVoxels = 1.0;

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

void initializeOpenVdb() {
  // openvdb::initialize registers grid types in process-wide tables; once is enough and it is not
  // safe to race, so several reconstructions on several threads share one call.
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

/// The voxels of the leaf at (ox, oy, oz) from the `count` sphere centres (index space) of
/// rasterizeSpheres: `v` the minimum over the spheres of float(dx (|c - P| - R)) where
/// |c - P|^2 < max2 (else `background`), `exact` 1 where some |c - P|^2 <= min2. Rows are
/// computed whole and branch-free (the compiler vectorises the z loop), a row outside every
/// sphere's reach skipped; the expressions are ParticlesToLevelSet's (x2 + y2, then + z2, in
/// double).
SLUICE_VECTOR_CLONES void sphereLeaf(const openvdb::Vec3d* __restrict centres, std::size_t count,
                                     int ox, int oy, int oz, double dx, double R, double reach,
                                     double max2, double min2, float background,
                                     float* __restrict v, std::uint8_t* __restrict exact) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::fill_n(v, 512, background);
  std::fill_n(exact, 512, std::uint8_t(0));
  for (std::size_t i = 0; i < count; ++i) {
    const openvdb::Vec3d P = centres[i];
    // The z range of the sphere's bounding box in the leaf (ParticlesToLevelSet's lo, hi): a
    // voxel beyond it is out of reach anyway. A bound known only at run time also keeps GCC
    // from unrolling the row loop completely, the form it then fails to vectorise.
    const int z0 = std::max(0, openvdb::math::Floor(P[2] - reach) - oz);
    const int z1 = std::min(8, openvdb::math::Ceil(P[2] + reach) - oz + 1);
    if (z0 >= z1) continue;
    double z2[8];
    for (int z = 0; z < 8; ++z)
      z2[z] = openvdb::math::Pow2((oz + z) - P[2]);
    for (int x = 0; x < 8; ++x) {
      const double x2 = openvdb::math::Pow2((ox + x) - P[0]);
      if (x2 >= max2) continue;
      for (int y = 0; y < 8; ++y) {
        const double x2y2 = x2 + openvdb::math::Pow2((oy + y) - P[1]);
        if (x2y2 >= max2) continue;
        float* row = v + x * 64 + y * 8;
        // Branch-free, vectorised: out of reach is +inf, which the minimum ignores.
        for (int z = z0; z < z1; ++z) {
          const double x2y2z2 = x2y2 + z2[z];
          const double e = dx * (std::sqrt(x2y2z2) - R);
          const float d = static_cast<float>(x2y2z2 < max2 ? e : kInf);
          row[z] = d < row[z] ? d : row[z];
        }
        // A particle on (or, with a radius over the half width, near) a voxel centre: rare,
        // so apart from the vectorised row.
        if (x2y2 <= min2)
          for (int z = 0; z < 8; ++z)
            if (x2y2 + z2[z] <= min2) exact[x * 64 + y * 8 + z] = 1;
      }
    }
  }
}

/// The union of spheres of radius `radius` (m) around `positions` into the empty narrow-band
/// level set `grid`: the same tree, values and active states as OpenVDB's
/// ParticlesToLevelSet::rasterizeSpheres + finalize(prune) (kept term for term: the index-space
/// centre from the grid's map, squared distances in double, d = float(dx (|c - P| - R)) for every
/// voxel closer than R + halfwidth, the union as the minimum, a voxel with a particle exactly on
/// its centre inactive at -background, then pruneLevelSet), but gathered per leaf: the particles
/// binned by the leaf of their centre, each touched leaf computed densely from the particles of
/// its 27 neighbour bins (the reach R + halfwidth, 5 voxels at the defaults, is under a leaf), in
/// parallel without the per-thread grids OpenVDB unions afterwards. Measured on the refined dam
/// break's 100k shell spheres: docs/surface.md, "Session 7". Returns the particles ignored as
/// OpenVDB does (a radius under 1.5 or over 100 voxels: all of them).
std::size_t rasterizeSpheres(GridT& grid, const std::vector<Eigen::Vector3f>& positions,
                             double radius) {
  const double dx = grid.voxelSize()[0], R = radius / dx, w = grid.background() / dx;
  if (R < 1.5 || R > 100.0) return positions.size();  // ParticlesToLevelSet's mRmin, mRmax
  const double max = R + w, max2 = max * max, min2 = std::pow(std::max(0.0, R - w), 2);
  const float background = grid.background(), inside = -background;
  const detail::LeafBins bins(positions, *grid.transform().baseMap());
  const std::vector<openvdb::Coord>& leaves = bins.leaves;
  using Leaf = GridT::TreeType::LeafNodeType;
  std::vector<std::unique_ptr<Leaf>> built(leaves.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size(), 16), [&](const auto& r) {
    std::vector<openvdb::Vec3d> near;
    for (std::size_t l = r.begin(); l < r.end(); ++l) {
      const openvdb::Coord o = leaves[l];
      float v[512];
      std::uint8_t exact[512];
      near.clear();
      bins.forEachNear(o, [&](std::uint32_t i) { near.push_back(bins.centres[i]); });
      sphereLeaf(near.data(), near.size(), o.x(), o.y(), o.z(), dx, R, max, max2, min2, background,
                 v, exact);
      // Written straight into the leaf's buffer and value mask (v <= background everywhere).
      std::uint8_t touched = 0;
      for (int i = 0; i < 512; ++i)
        touched |= exact[i] | static_cast<std::uint8_t>(v[i] < background);
      if (!touched) continue;
      auto leaf = std::make_unique<Leaf>(o, background, false);
      float* data = leaf->buffer().data();
      auto& on = leaf->getValueMask();
      for (int word = 0; word < 8; ++word) {
        std::uint64_t bits = 0;
        for (int b = 0; b < 64; ++b) {
          const int i = 64 * word + b;
          data[i] = exact[i] ? inside : v[i];
          bits |= std::uint64_t(!exact[i] & (v[i] < background)) << b;
        }
        on.template getWord<std::uint64_t>(word) = bits;
      }
      built[l] = std::move(leaf);
    }
  });
  for (auto& leaf : built)
    if (leaf) grid.tree().addLeaf(leaf.release());
  openvdb::tools::pruneLevelSet(grid.tree());
  return 0;
}

/// Mean height above the particle-centre plane of the union of spheres of radius r over one
/// face cell of a cubic lattice of spacing dp: the integral of sqrt(r^2 - x^2 - y^2) over the
/// square |x|, |y| <= dp/2 (every point of it lies in the sphere of the particle below it when
/// r >= dp/sqrt(2)). Midpoint rule, deterministic.
double meanFaceHeight(double r, double dp) {
  constexpr int kSamples = 64;
  double sum = 0.0;
  for (int i = 0; i < kSamples; ++i) {
    for (int j = 0; j < kSamples; ++j) {
      const double x = ((i + 0.5) / kSamples - 0.5) * dp;
      const double y = ((j + 0.5) / kSamples - 0.5) * dp;
      sum += std::sqrt(std::max(0.0, r * r - x * x - y * y));
    }
  }
  return sum / (kSamples * kSamples);
}

using BoolLeaf = openvdb::BoolTree::LeafNodeType;
using LeafMask = BoolLeaf::NodeMaskType;

/// Erosion (kDilate false) or dilation of the active voxels of `in` by a (2w+1)^3 box, w <= 4:
/// the same set as OpenVDB's erodeActiveValues / dilateActiveValues(in, w, NN_FACE_EDGE_VERTEX)
/// for a tree without active tiles (w iterations of the 26-neighbourhood are the box), computed
/// separably per leaf: the leaf and its 26 neighbours as a (8 + 2w)^3 window of bit rows, then
/// 2w shifted ANDs (ORs) along z, y and x. OpenVDB erodes by dilating the complement over a copy
/// of the topology; on the 1M-particle block this takes a fraction of its time (docs/surface.md,
/// "Session 5"). Returns the (origin, mask) of every leaf with a voxel on.
template <bool kDilate>
std::vector<std::pair<openvdb::Coord, LeafMask>> boxMorphology(const openvdb::BoolTree& in, int w) {
  std::vector<openvdb::Coord> origins;
  for (auto it = in.cbeginLeaf(); it; ++it)
    origins.push_back(it->origin());
  if (kDilate) {
    origins = neighbourLeaves(origins);
  } else {
    std::sort(origins.begin(), origins.end());
  }
  std::vector<std::pair<openvdb::Coord, LeafMask>> out(origins.size());
  const int width = 8 + 2 * w;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, origins.size(), 64), [&](const auto& r) {
    openvdb::tree::ValueAccessor<const openvdb::BoolTree> acc(in);
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const openvdb::Coord o = origins[i];
      const BoolLeaf* nb[3][3][3];
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b)
          for (int c = 0; c < 3; ++c)
            nb[a][b][c] = acc.probeConstLeaf(o.offsetBy(8 * (a - 1), 8 * (b - 1), 8 * (c - 1)));
      // A full leaf stays full under a dilation; under an erosion, when its 26 neighbours are
      // full too (the deep interior of a fluid).
      const auto isFull = [](const BoolLeaf* l) { return l && l->getValueMask().isOn(); };
      bool passThrough = isFull(nb[1][1][1]);
      if (!kDilate)
        for (int a = 0; a < 27 && passThrough; ++a)
          passThrough = isFull(nb[a / 9][a / 3 % 3][a % 3]);
      if (passThrough) {
        out[i] = {o, LeafMask(true)};
        continue;
      }
      // z rows of the window: bit k of row (X, Y) is z = k - w of the column at x = X - w,
      // y = Y - w (a voxel's bit in a leaf mask: x * 64 + y * 8 + z; byte x * 8 + y holds its
      // z row). After the z pass, bit z of zr[X][Y] is the op over z - w .. z + w.
      std::uint8_t zr[16][16];
      for (int X = 0; X < width; ++X) {
        const int gx = X - w + 8, la = gx / 8, lx = gx % 8;
        for (int Y = 0; Y < width; ++Y) {
          const int gy = Y - w + 8, lb = gy / 8, ly = gy % 8;
          std::uint32_t full = 0;
          for (int c = 0; c < 3; ++c)
            if (const BoolLeaf* l = nb[la][lb][c])
              full |= std::uint32_t(l->getValueMask().template getWord<std::uint8_t>(lx * 8 + ly))
                      << (8 * c);
          const std::uint32_t row = full >> (8 - w);
          std::uint32_t v = row;
          for (int j = 1; j <= 2 * w; ++j)
            v = kDilate ? (v | row >> j) : (v & row >> j);
          zr[X][Y] = static_cast<std::uint8_t>(v);
        }
      }
      std::uint8_t yr[16][8];
      for (int X = 0; X < width; ++X)
        for (int y = 0; y < 8; ++y) {
          std::uint8_t v = zr[X][y];
          for (int j = 1; j <= 2 * w; ++j)
            v = kDilate ? (v | zr[X][y + j]) : (v & zr[X][y + j]);
          yr[X][y] = v;
        }
      LeafMask m;
      for (int x = 0; x < 8; ++x)
        for (int y = 0; y < 8; ++y) {
          std::uint8_t v = yr[x][y];
          for (int j = 1; j <= 2 * w; ++j)
            v = kDilate ? (v | yr[x + j][y]) : (v & yr[x + j][y]);
          m.template getWord<std::uint8_t>(x * 8 + y) = v;
        }
      out[i] = {o, m};
    }
  });
  out.erase(std::remove_if(out.begin(), out.end(), [](const auto& l) { return l.second.isOff(); }),
            out.end());
  return out;
}

/// The tree of boxMorphology's leaves.
openvdb::BoolTree::Ptr toTree(const std::vector<std::pair<openvdb::Coord, LeafMask>>& leaves) {
  auto tree = std::make_shared<openvdb::BoolTree>(false);
  for (const auto& [origin, mask] : leaves)
    tree->touchLeaf(origin)->setValueMask(mask);
  return tree;
}

/// Dilation (`dilate`) or erosion of the active voxels of `tree` by a (2w+1)^3 box (w iterations
/// of the 26-neighbourhood). boxMorphology where it gives the same voxels, a tree without active
/// tiles and w <= 4 (the trees of the default voxel sizes; a coarse voxel's interior can hold
/// whole tiles); OpenVDB's dilateActiveValues / erodeActiveValues otherwise, in place. Returns the
/// result (a new tree, or `tree`).
openvdb::BoolTree::Ptr morphology(openvdb::BoolTree::Ptr tree, int w, bool dilate) {
  if (w <= 4 && !tree->hasActiveTiles())
    return toTree(dilate ? boxMorphology<true>(*tree, w) : boxMorphology<false>(*tree, w));
  if (dilate) {
    openvdb::tools::dilateActiveValues(*tree, w, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                       openvdb::tools::IGNORE_TILES);
  } else {
    openvdb::tools::erodeActiveValues(*tree, w, openvdb::tools::NN_FACE_EDGE_VERTEX,
                                      openvdb::tools::IGNORE_TILES);
  }
  return tree;
}

/// Deactivates the voxels of `grid` in `deep` (at the inside value): the trim of the interior.
/// Leaves without a voxel in `deep` are left as they are.
void deactivateDeep(GridT& grid, const openvdb::BoolTree& deep) {
  const float inside = -grid.background();
  openvdb::tree::LeafManager<GridT::TreeType> leaves(grid.tree());
  leaves.foreach ([&](GridT::TreeType::LeafNodeType& leaf, std::size_t) {
    const auto* maskLeaf = deep.probeConstLeaf(leaf.origin());
    if (!maskLeaf) return;
    for (auto it = maskLeaf->cbeginValueOn(); it; ++it)
      leaf.setValueOff(it.pos(), inside);
  });
}

/// Deactivates the voxels whose whole (2w+1)^3 neighbourhood is inside: ParticlesToLevelSet
/// leaves every voxel of a block of fluid active (a sphere's inside value never goes below -r),
/// and the filters would otherwise work on the volume instead of the band.
void trimInterior(GridT& grid) {
  deactivateDeep(grid, *morphology(openvdb::tools::sdfInteriorMask(grid.tree(), 0.0f),
                                   static_cast<int>(kHalfWidth), /*dilate=*/false));
  openvdb::tools::pruneLevelSet(grid.tree());
}

/// Marks the voxels around the interior (untagged) particles as inside and trims the interior
/// (trimInterior): the union of the surface shell's spheres and these voxels is the union of
/// every particle's sphere up to the interior, which the filters never see. Each particle marks
/// its voxel, then a closing (dilate reach + 1, erode 1) fills the lattice cells between particles
/// and any one- or two-voxel holes of a disordered distribution. The marked region reaches
/// ceil(dp / 2 voxel) voxels (0.87 dp at the default voxel, diagonally) beyond an interior
/// particle; interior particles lie at least one spacing inside the outer layer's centres, whose
/// spheres reach 0.9 dp beyond them, so the zero crossing stays the shell's.
/// The result is exactly that of marking the voxels (min(value, inside), active) and then
/// trimInterior, but the trim's mask is taken from the masks (the filled grid's interior is the
/// marked voxels and the shell's interior), and a leaf that the trim would switch off entirely
/// and that holds no shell sphere becomes an inside tile at once: most of a fluid's volume never
/// gets a leaf of floats (docs/surface.md, "Session 8").
void fillInterior(GridT& grid, const std::vector<Eigen::Vector3f>& interior, double dp,
                  double voxel) {
  if (interior.empty()) {
    trimInterior(grid);
    return;
  }
  // Marked in fixed chunks, a tree each, in parallel, then united in chunk order (a union of
  // voxel sets: the same tree whatever the threads).
  constexpr std::size_t kChunk = 1 << 16;
  std::vector<openvdb::BoolTree> parts((interior.size() + kChunk - 1) / kChunk,
                                       openvdb::BoolTree(false));
  const openvdb::math::Transform& xf = grid.transform();
  tbb::parallel_for(std::size_t(0), parts.size(), [&](std::size_t c) {
    openvdb::tree::ValueAccessor<openvdb::BoolTree> acc(parts[c]);
    for (std::size_t i = c * kChunk; i < std::min(interior.size(), (c + 1) * kChunk); ++i) {
      const auto& p = interior[i];
      acc.setValueOn(xf.worldToIndexCellCentered(openvdb::Vec3d(p.x(), p.y(), p.z())), true);
    }
  });
  auto marked = std::make_shared<openvdb::BoolTree>(false);
  for (const auto& part : parts)
    marked->topologyUnion(part);
  const int reach = std::max(1, static_cast<int>(std::ceil(0.5 * dp / voxel - 1e-9)));
  const auto closed = morphology(morphology(marked, reach + 1, /*dilate=*/true), 1, false);
  const openvdb::BoolTree& mask = *closed;
  // The trim's mask: the interior of the filled grid, eroded.
  auto filledInterior = openvdb::tools::sdfInteriorMask(grid.tree(), 0.0f);
  filledInterior->topologyUnion(mask);
  const auto deep = morphology(filledInterior, static_cast<int>(kHalfWidth), /*dilate=*/false);
  using Leaf = GridT::TreeType::LeafNodeType;
  std::vector<std::pair<const openvdb::BoolTree::LeafNodeType*, Leaf*>> pairs;
  std::vector<openvdb::Coord> insideTiles;
  for (auto it = mask.cbeginLeaf(); it; ++it) {
    const openvdb::Coord o = it->origin();
    Leaf* leaf = grid.tree().probeLeaf(o);
    if (!leaf) {
      const auto* deepLeaf = deep->probeConstLeaf(o);
      if (deepLeaf && deepLeaf->isValueMaskOn()) {
        insideTiles.push_back(o);
        continue;
      }
      leaf = grid.tree().touchLeaf(o);
    }
    pairs.emplace_back(&*it, leaf);
  }
  const float inside = -grid.background();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pairs.size(), 16), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      Leaf& leaf = *pairs[i].second;
      for (auto it = pairs[i].first->cbeginValueOn(); it; ++it)
        leaf.setValueOn(it.pos(), std::min(leaf.getValue(it.pos()), inside));
    }
  });
  deactivateDeep(grid, *deep);
  for (const auto& o : insideTiles)
    grid.tree().addTile(1, o, inside, false);
  openvdb::tools::pruneLevelSet(grid.tree());
}

/// Unions a sphere of radius `dropRadius` (m) around each of `drops` into the level set (the
/// exact signed distance within the narrow band, min with what is there). The volume-equivalent
/// radius (3/4pi)^(1/3) dp (plus kDropMeshAllowance) keeps a drop's mesh at dp^3, the fluid it
/// stands for. Serial: drops are few, and min is order-independent anyway.
void stampDrops(GridT& grid, const std::vector<Eigen::Vector3f>& drops, double dropRadius) {
  if (drops.empty()) return;
  const double voxel = grid.voxelSize()[0];
  const float background = grid.background();
  const int reach = static_cast<int>(std::ceil((dropRadius + background) / voxel)) + 1;
  auto acc = grid.getAccessor();
  const openvdb::math::Transform& xf = grid.transform();
  for (const auto& p : drops) {
    const openvdb::Vec3d c = xf.worldToIndex(openvdb::Vec3d(p.x(), p.y(), p.z()));
    const openvdb::Coord c0 = openvdb::Coord::round(c);
    for (int i = -reach; i <= reach; ++i) {
      for (int j = -reach; j <= reach; ++j) {
        for (int k = -reach; k <= reach; ++k) {
          const openvdb::Coord ijk = c0.offsetBy(i, j, k);
          const double d = (ijk.asVec3d() - c).length() * voxel - dropRadius;
          if (d >= background) continue;
          const float v = std::max(static_cast<float>(d), -background);
          if (v < acc.getValue(ijk)) acc.setValueOn(ijk, v);
        }
      }
    }
  }
}

using TrackerT = openvdb::tools::LevelSetTracker<GridT>;
using FloatLeaf = GridT::TreeType::LeafNodeType;

using WenoWindow = LeafWindow<3, 1>;
using CurvatureWindow = LeafWindow<1, 2>;

/// `row(c, out)` computes the 8 values of the z row at `c` in a `Window`; the rows of a leaf
/// with an active voxel are computed whole (the vectorised update) and kept for the active
/// voxels only, in `result` (the leaf's values, x * 64 + y * 8 + z).
template <class Window, class RowFn>
[[gnu::always_inline]] inline void updateLeafRows(const float* window, const LeafMask& mask,
                                                  float* result, const RowFn& row) {
  for (int x = 0; x < 8; ++x)
    for (int y = 0; y < 8; ++y) {
      const unsigned bits = mask.template getWord<std::uint8_t>(x * 8 + y);
      if (!bits) continue;
      float v[8];
      row(window + Window::at(x, y, 0), v);
      for (int z = 0; z < 8; ++z)
        if (bits >> z & 1u) result[x * 64 + y * 8 + z] = v[z];
    }
}

/// One Jacobi update of the active voxels of `leafs`: `leafFn(window, mask, result)` updates one
/// leaf (updateLeafRows) from a `Window` gathered once per leaf into the leaves' aux buffer 1,
/// which then replaces the leaf buffers (inactive voxels keep their values).
template <class Window, class Leafs, class LeafFn>
void updateActiveRows(Leafs& leafs, const LeafFn& leafFn) {
  tbb::parallel_for(leafs.leafRange(1), [&](const auto& range) {
    openvdb::tree::ValueAccessor<const GridT::TreeType> acc(leafs.tree());
    auto window = std::make_unique<Window>();
    for (auto it = range.begin(); it; ++it) {
      window->gather(*it, acc);
      leafFn(window->data(), it->getValueMask(), it.buffer(1).data());
    }
  });
  leafs.swapLeafBuffer(1, false);
}

/// Jiang & Peng 2000's fifth-order WENO approximation of a one-sided derivative from the five
/// first differences v1..v5 (unscaled, world units): OpenVDB 10's math::WENO5 with its defaults
/// (Shu's weights gamma = 0.1, 0.6, 0.3 over (beta + eps)^2, eps = 1e-8) term for term, but in
/// float throughout where OpenVDB widens to double (its constants are doubles): the double
/// divisions were most of a reinitialisation sweep's time. Measured against OpenVDB's arithmetic
/// on the 786k refined dam break: the same triangles, vertices within 1.4e-4 voxel, sweeps 1.6x
/// faster (docs/surface.md, "Session 7"). Forced inline: called 6 times a voxel, and only inlined
/// does the row vectorise.
[[gnu::always_inline]] inline float weno5(float v1, float v2, float v3, float v4, float v5) {
  constexpr float kC = 13.0f / 12.0f, kEps = 1.0e-8f;
  const auto sq = [](float x) { return x * x; };
  const float b1 = kC * sq(v1 - 2.0f * v2 + v3) + 0.25f * sq(v1 - 4.0f * v2 + 3.0f * v3) + kEps;
  const float b2 = kC * sq(v2 - 2.0f * v3 + v4) + 0.25f * sq(v2 - v4) + kEps;
  const float b3 = kC * sq(v3 - 2.0f * v4 + v5) + 0.25f * sq(3.0f * v3 - 4.0f * v4 + v5) + kEps;
  const float a1 = 0.1f / sq(b1), a2 = 0.6f / sq(b2), a3 = 0.3f / sq(b3);
  return (a1 * (2.0f * v1 - 7.0f * v2 + 11.0f * v3) + a2 * (5.0f * v3 - v2 + 2.0f * v4) +
          a3 * (2.0f * v3 + 5.0f * v4 - v5)) /
         (6.0f * (a1 + a2 + a3));
}

/// One reinitialisation update for the 8 voxels of the z row starting at `c` (a LeafWindow
/// pointer): the update of LevelSetTracker's Normalizer::eval with HJWENO5_BIAS (HJ-WENO5
/// one-sided differences along each axis, weno5 above; math::GodunovsNormSqrd with std::max /
/// std::min spelled as value selects; the Euler step of |grad phi| = 1). The scheme:
/// reinitialisation towards |grad phi| = 1 (Sussman, Smereka & Osher 1994) with the smoothed sign
/// of Peng et al. 1999 and fifth-order WENO differences for Hamilton-Jacobi equations (Jiang &
/// Peng 2000). Branch-free over the row, so the compiler vectorises it (with -fno-math-errno
/// -fno-trapping-math on this file).
[[gnu::always_inline]] inline void reinitRow(const float* c, float* out, float dt, float invDx) {
  using openvdb::math::Pow2;
  constexpr int sx = WenoWindow::kSide * WenoWindow::kSide, sy = WenoWindow::kSide;
  const auto mx = [](float a, float b) { return a < b ? b : a; };  // std::max
  const auto mn = [](float a, float b) { return b < a ? b : a; };  // std::min
  // OpenVDB's D1<FD_HJWENO5> / D1<BD_HJWENO5>: WENO5 of the first differences, forward
  // (xp3 - xp2, ..., xm1 - xm2) and backward (xm2 - xm3, ..., xp2 - xp1), s the stride.
  const auto fd = [](const float* p, int s) {
    return weno5(p[3 * s] - p[2 * s], p[2 * s] - p[s], p[s] - p[0], p[0] - p[-s],
                 p[-s] - p[-2 * s]);
  };
  const auto bd = [](const float* p, int s) {
    return weno5(p[-2 * s] - p[-3 * s], p[-s] - p[-2 * s], p[0] - p[-s], p[s] - p[0],
                 p[2 * s] - p[s]);
  };
  for (int z = 0; z < 8; ++z) {
    const float* p = c + z;
    const float fx = fd(p, sx), bx = bd(p, sx), fy = fd(p, sy), by = bd(p, sy);
    const float fz = fd(p, 1), bz = bd(p, 1);
    const float phi0 = p[0], zero = 0.0f;
    const float outside = mx(Pow2(mx(bx, zero)), Pow2(mn(fx, zero))) +
                          mx(Pow2(mx(by, zero)), Pow2(mn(fy, zero))) +
                          mx(Pow2(mx(bz, zero)), Pow2(mn(fz, zero)));
    const float inside = mx(Pow2(mn(bx, zero)), Pow2(mx(fx, zero))) +
                         mx(Pow2(mn(by, zero)), Pow2(mx(fy, zero))) +
                         mx(Pow2(mn(bz, zero)), Pow2(mx(fz, zero)));
    const float normSqGradPhi = phi0 > 0 ? outside : inside;
    float d = phi0 / (openvdb::math::Sqrt(Pow2(phi0) + normSqGradPhi) +
                      openvdb::math::Tolerance<float>::value());
    d = phi0 - dt * d * (openvdb::math::Sqrt(normSqGradPhi) * invDx - 1.0f);
    out[z] = d;
  }
}

/// reinitRow over the active rows of one leaf (updateLeafRows), AVX2 where the CPU has it.
SLUICE_VECTOR_CLONES void reinitLeaf(const float* window, const LeafMask& mask, float* result,
                                     float dt, float invDx) {
  // The lambda inlined too (its own function would be the baseline's, not this clone's).
  updateLeafRows<WenoWindow>(
      window, mask, result, [&](const float* c, float* out) __attribute__((always_inline)) {
        reinitRow(c, out, dt, invDx);
      });
}

/// `sweeps` reinitialisation sweeps of the band: LevelSetTracker::normalize() with its defaults
/// (HJWENO5_BIAS, TVD_RK1, no mask; an Euler step of |grad phi| = 1 with dt = 0.3 dx, Jacobi
/// over the active voxels), in float (reinitRow), the stencil reading a dense LeafWindow
/// gathered once per leaf instead of 19 accessor look-ups per voxel, the rows vectorised.
void normalizeBand(TrackerT& tracker, int sweeps) {
  if (sweeps <= 0) return;
  auto& leafs = tracker.leafs();
  const float dx = tracker.voxelSize(), dt = dx * 0.3f, invDx = 1.0f / dx;
  leafs.rebuildAuxBuffers(1);
  for (int n = 0; n < sweeps; ++n)
    updateActiveRows<WenoWindow>(leafs, [&](const float* w, const LeafMask& m, float* out) {
      reinitLeaf(w, m, out, dt, invDx);
    });
  leafs.removeAuxBuffers();
}

/// LevelSetTracker::track() with normalizeBand: grow the band by a face layer, `sweeps`
/// reinitialisation sweeps, trim and prune. Without sweeps the grown layer keeps its inactive
/// values, +-background, which the trim switches off again at once: only the trim and prune are
/// left (the same values; the re-tracking after every curvature step but the last). This holds
/// because every inactive value of the chain's grids is exactly +-background: the rasteriser,
/// the fill and the trim write nothing else.
void trackBand(TrackerT& tracker, int sweeps) {
  if (sweeps > 0) {
    openvdb::tools::dilateActiveValues(tracker.leafs(), 1, openvdb::tools::NN_FACE,
                                       openvdb::tools::IGNORE_TILES);
    normalizeBand(tracker, sweeps);
  }
  tracker.prune();
}

/// One mean-curvature step for the 8 voxels of the z row starting at `c` (a CurvatureWindow
/// pointer): phi + dt |grad phi| kappa with exactly the arithmetic of OpenVDB's
/// CurvatureStencil::meanCurvatureNormGrad (central differences, unscaled: first differences
/// in float, then widened to double, as the stencil does; 0 where the gradient vanishes), so the
/// same values bit for bit; branch-free, vectorised. Mean-curvature flow of a level set: Osher &
/// Fedkiw 2003, ch. 4.
[[gnu::always_inline]] inline void curvatureRow(const float* c, float* out, float dt,
                                                float invDx2) {
  constexpr int sx = CurvatureWindow::kSide * CurvatureWindow::kSide, sy = CurvatureWindow::kSide;
  using openvdb::math::Pow2;
  for (int z = 0; z < 8; ++z) {
    const float* p = c + z;
    const float v0 = p[0], v1 = p[-sx], v2 = p[sx], v3 = p[-sy], v4 = p[sy], v5 = p[-1], v6 = p[1];
    const double Dx = 0.5 * (v2 - v1), Dy = 0.5 * (v4 - v3), Dz = 0.5 * (v6 - v5);
    const double Dx2 = Dx * Dx, Dy2 = Dy * Dy, Dz2 = Dz * Dz, normGrad2 = Dx2 + Dy2 + Dz2;
    const double Dxx = v2 - 2 * v0 + v1, Dyy = v4 - 2 * v0 + v3, Dzz = v6 - 2 * v0 + v5;
    const double Dxy = 0.25 * (p[sx + sy] - p[sx - sy] + p[-sx - sy] - p[-sx + sy]);
    const double Dxz = 0.25 * (p[sx + 1] - p[sx - 1] + p[-sx - 1] - p[-sx + 1]);
    const double Dyz = 0.25 * (p[sy + 1] - p[sy - 1] + p[-sy - 1] - p[-sy + 1]);
    const double alpha = Dx2 * (Dyy + Dzz) + Dy2 * (Dxx + Dzz) + Dz2 * (Dxx + Dyy) -
                         2 * (Dx * (Dy * Dxy + Dz * Dxz) + Dy * Dz * Dyz);
    const double normGrad = std::sqrt(normGrad2);
    const float k = normGrad2 <= openvdb::math::Tolerance<double>::value()
                        ? 0.0f
                        : static_cast<float>(alpha * invDx2 / (2 * Pow2(normGrad)));
    out[z] = v0 + dt * k;
  }
}

/// curvatureRow over the active rows of one leaf (updateLeafRows), AVX2 where the CPU has it.
SLUICE_VECTOR_CLONES void curvatureLeaf(const float* window, const LeafMask& mask, float* result,
                                        float dt, float invDx2) {
  updateLeafRows<CurvatureWindow>(
      window, mask, result, [&](const float* c, float* out) __attribute__((always_inline)) {
        curvatureRow(c, out, dt, invDx2);
      });
}

/// One step of LevelSetFilter::meanCurvature() (phi += dt |grad phi| kappa, dt = dx^2 / 3) by
/// curvatureRow over a CurvatureWindow per leaf (the same values), then trackBand with `sweeps`.
void meanCurvatureStep(TrackerT& tracker, int sweeps) {
  auto& leafs = tracker.leafs();
  const float dx = tracker.voxelSize(), dt = openvdb::math::Pow2(dx) / 3.0f;
  // CurvatureStencil(grid, dx)'s constants: 1 / (2 dx) and 1 / dx^2, each rounded to float.
  const float inv2Dx = static_cast<float>(0.5 / static_cast<double>(dx));
  const float invDx2 = static_cast<float>(4.0 * inv2Dx * inv2Dx);
  leafs.rebuildAuxBuffers(1, false);
  updateActiveRows<CurvatureWindow>(leafs, [&](const float* w, const LeafMask& m, float* out) {
    curvatureLeaf(w, m, out, dt, invDx2);
  });
  trackBand(tracker, sweeps);
}

/// An empty narrow-band level set with cubic voxels of side `voxel` (m).
GridT::Ptr makeGrid(double voxel) {
  auto grid = GridT::create(static_cast<float>(kHalfWidth * voxel));
  grid->setTransform(openvdb::math::Transform::createLinearTransform(voxel));
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  return grid;
}

void writeVdb(const std::filesystem::path& path, GridT::Ptr grid) {
  grid->setName("surface");
  writeFileAtomically(path, [&](const std::filesystem::path& tmp) {
    try {
      openvdb::io::File file(tmp.string());
      file.write({grid});
      file.close();
    } catch (const openvdb::Exception& e) {
      throw InputError(path.string() + ": cannot write: " + e.what());
    }
  });
}

/// The mesh of `grid`'s zero crossing by openvdb::tools::volumeToMesh at `adaptivity` (> 0: the
/// cells of flat regions merged), its polygons wound counter-clockwise seen from outside, and
/// its vertex normals (detail::vertexNormals).
void meshOpenVdb(const GridT& grid, double adaptivity, render::Mesh& mesh) {
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> tris;
  std::vector<openvdb::Vec4I> quads;
  openvdb::tools::volumeToMesh(grid, points, tris, quads, 0.0, adaptivity);

  mesh.vertices.resize(points.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size(), 1 << 14), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i)
      mesh.vertices[i] = Eigen::Vector3f(points[i].x(), points[i].y(), points[i].z());
  });
  // volumeToMesh winds its polygons clockwise seen from outside (the Houdini convention);
  // OpenGL's front faces are counter-clockwise, so every polygon is reversed. Each polygon has
  // its fixed place in the list (the triangles, then two per quad), filled in parallel.
  mesh.triangles.resize(tris.size() + 2 * quads.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, tris.size(), 1 << 14), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i)
      mesh.triangles[i] = {tris[i][2], tris[i][1], tris[i][0]};
  });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, quads.size(), 1 << 14), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      // Split along the shorter diagonal: better-shaped triangles, and a rule that depends on the
      // geometry only, so the split is as deterministic as the points.
      const auto& q = quads[i];
      auto* out = &mesh.triangles[tris.size() + 2 * i];
      const float d02 = (points[q[0]] - points[q[2]]).lengthSqr();
      const float d13 = (points[q[1]] - points[q[3]]).lengthSqr();
      if (d02 <= d13) {
        out[0] = {q[2], q[1], q[0]};
        out[1] = {q[0], q[3], q[2]};
      } else {
        out[0] = {q[3], q[1], q[0]};
        out[1] = {q[3], q[2], q[1]};
      }
    }
  });

  // Normals: the level set's gradient (central differences of trilinear samples, half a voxel
  // apart) points out of the fluid because the inside is negative.
  mesh.normals.resize(points.size());
  detail::vertexNormals(grid, points, mesh.normals);
}

render::Mesh reconstruct(const sim::ParticleFrame& frame, const SurfaceParams& params,
                         SurfaceStats* stats, const std::filesystem::path* vdbPath) {
  if (auto errors = params.validate(); !errors.empty()) throw InputError(std::move(errors));
  SurfaceStats local;
  SurfaceStats& st = stats ? *stats : local;
  st = SurfaceStats{};
  render::Mesh mesh;
  if (frame.positions.empty()) {
    if (vdbPath) {
      initializeOpenVdb();
      writeVdb(*vdbPath, makeGrid(params.voxelRatio * (frame.spacing > 0.0 ? frame.spacing : 1.0)));
    }
    return mesh;
  }
  if (frame.dimension != 3) {
    throw Error("surface reconstruction needs a 3D frame, got dimension " +
                std::to_string(frame.dimension));
  }
  if (!(std::isfinite(frame.spacing) && frame.spacing > 0.0)) {
    throw InputError("surface reconstruction: particle spacing must be > 0, got " +
                     fmt(frame.spacing));
  }
  for (std::size_t i = 0; i < frame.positions.size(); ++i) {
    if (!frame.positions[i].allFinite()) {
      throw NumericalError("surface reconstruction: particle " + std::to_string(i) +
                           " has a non-finite position");
    }
  }
  initializeOpenVdb();

  const double dp = frame.spacing;
  const double voxel = params.voxelRatio * dp;
  const double radius = params.radiusRatio * dp;

  using Clock = std::chrono::steady_clock;
  const auto since = [](Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
  };
  auto t0 = Clock::now();
  // Spray: a particle with no other one within `isolation` never merges with the rest (the
  // filter chain: the dilated spheres, radius r + dp/2, do not touch; averaged positions: no
  // point of space averages it with another one), so it skips the rasterisation and smoothing and
  // becomes its own sphere of the volume-equivalent radius (stampDrops).
  const double dilation = params.smoothIterations > 0 ? kDilationRatio * dp : 0.0;
  const double isolation = params.method == SmoothMethod::FilterChain
                               ? 2.0 * (radius + dilation)
                               : 2.0 * std::max(radius, params.averagingRatio * dp);
  // The tags: the frame's (the app's tagging stage, shared with the particle exports), or
  // computed here for an untagged frame.
  std::vector<std::uint8_t> ownTags;
  if (frame.surfaceTags.empty()) {
    ownTags = tagSurface(frame, params.tagging);
  } else if (frame.surfaceTags.size() != frame.positions.size()) {
    throw Error("surface reconstruction: " + std::to_string(frame.surfaceTags.size()) +
                " surface tags for " + std::to_string(frame.positions.size()) + " particles");
  }
  const std::vector<std::uint8_t>& tags = frame.surfaceTags.empty() ? ownTags : frame.surfaceTags;
  st.particlesTagged =
      static_cast<std::size_t>(std::count_if(tags.begin(), tags.end(), [](auto t) { return t; }));
  // An isolated particle is a surface particle (its density is the self-term alone), so the
  // search at `isolation` runs for the tagged ones, and stops at the first neighbour.
  const std::vector<std::uint8_t> isolated = isolatedParticles(frame, isolation, tags);
  std::vector<Eigen::Vector3f> drops;
  for (std::size_t i = 0; i < frame.positions.size(); ++i)
    if (isolated[i]) drops.push_back(frame.positions[i]);
  st.particlesIsolated = drops.size();
  st.tagSeconds = since(t0);
  t0 = Clock::now();

  std::vector<Eigen::Vector3f> shell, interior, all;
  if (params.taggedRaster) {
    shell.reserve(st.particlesTagged);
    interior.reserve(frame.positions.size() - st.particlesTagged);
    // Averaged positions at the surface also weigh the particles up to one averaging support
    // below the tagged layer: they join the shell, or the tagged surface would lie up to a voxel
    // off the all-particle one (measured 1.17 voxels on the dam-break test frame).
    const std::vector<std::uint8_t> rasterTags =
        params.method == SmoothMethod::AveragedPositions
            ? expandTags(frame, tags, params.averagingRatio * dp)
            : tags;
    for (std::size_t i = 0; i < frame.positions.size(); ++i) {
      if (!isolated[i]) (rasterTags[i] ? shell : interior).push_back(frame.positions[i]);
    }
  } else if (!drops.empty()) {
    all.reserve(frame.positions.size() - drops.size());
    for (std::size_t i = 0; i < frame.positions.size(); ++i)
      if (!isolated[i]) all.push_back(frame.positions[i]);
  }
  const std::vector<Eigen::Vector3f>& rasterized =
      params.taggedRaster ? shell : (drops.empty() ? frame.positions : all);

  GridT::Ptr grid;
  if (params.method == SmoothMethod::AveragedPositions) {
    grid = rasterized.empty() ? makeGrid(voxel)
                              : detail::rasterizeAveragedSpheres(
                                    rasterized, radius, params.averagingRatio * dp, kHalfWidth,
                                    openvdb::math::Transform::createLinearTransform(voxel));
    grid->setGridClass(openvdb::GRID_LEVEL_SET);
    st.particlesRasterized = rasterized.size();
  } else {
    grid = makeGrid(voxel);
    // Nothing to rasterise when every particle is an isolated drop or lies inside the shell:
    // OpenVDB's PointPartitioner takes &coords[0] of its empty bin list then (UBSan: reference
    // binding to a null pointer, PointPartitioner.h:802).
    if (!rasterized.empty()) {
      st.particlesDropped = rasterizeSpheres(*grid, rasterized, radius);
    }
    st.particlesRasterized = rasterized.size() - st.particlesDropped;
  }
  if (st.particlesRasterized == 0 && interior.empty() && drops.empty()) {
    if (vdbPath) writeVdb(*vdbPath, grid);
    return mesh;
  }
  fillInterior(*grid, interior, dp, voxel);  // and the trim
  st.particlesRasterized += interior.size();
  st.rasterSeconds = since(t0);
  t0 = Clock::now();

  if (!rasterized.empty() || !interior.empty()) {
    TrackerT tracker(*grid);
    // A union of spheres is a signed distance only outside: inside a block the values never go
    // below -(r - 0.87 dp), so an erosion would open bubbles at the lattice cell centres. Two
    // reinitialisation sweeps make the band a distance field before anything erodes it. With a
    // dilation first, the re-tracking after the dilation's shift is that normalisation (the
    // shift of the union's exact outside distance is the exact dilation): two sweeps fewer
    // (measured: meshes within 0.1 voxel on average, docs/surface.md "Session 4").
    const bool chain = params.method == SmoothMethod::FilterChain;
    if (!(chain && dilation > 0.0)) normalizeBand(tracker, kInitialNormalizations);

    // Moves the surface by `distance` (world units, > 0 inward) in steps of at most one voxel,
    // re-tracking the band after each (see kMaxOffsetStepVoxels); `shiftOnly` shifts the values
    // in one step without re-tracking.
    const auto offset = [&](double distance, bool shiftOnly) {
      const int steps =
          shiftOnly ? 1
                    : static_cast<int>(
                          std::ceil(std::abs(distance) / (kMaxOffsetStepVoxels * voxel) - 1e-6));
      const float delta = static_cast<float>(distance / std::max(1, steps));
      for (int s = 0; s < steps; ++s) {
        tracker.leafs().foreach ([delta](GridT::TreeType::LeafNodeType& leaf, std::size_t) {
          for (auto it = leaf.beginValueOn(); it; ++it)
            it.setValue(*it + delta);
        });
        if (!shiftOnly) trackBand(tracker, kTrackNormalizations);
      }
    };

    // Closing chain: dilate, mean-curvature flow, erode. Smoothing the dilated surface flattens
    // the bumps between spheres and fills the creases narrower than the dilation, while small
    // drops, seen at a larger radius, shrink less than under bare curvature flow.
    // Spheres of radius r on a cubic lattice put a flat face at the mean height h(r) above the
    // outer particle centres, the fluid's face is at dp/2 (each particle owns a cube of side
    // dp): the erosion goes h(r) - dp/2 further, so the mesh encloses N dp^3.
    const double volumeErosion = std::max(0.0, meanFaceHeight(radius, dp) - 0.5 * dp);
    if (chain) {
      if (dilation > 0.0) offset(-dilation, false);
      // A curvature step moves the surface by dt * kappa, a fraction of a voxel (dt = dx^2/3,
      // |kappa| <= 2/r): the band is re-tracked (sweeps) after the last step only; after the
      // others only trimmed and pruned (trackBand without sweeps).
      for (int i = 0; i < params.smoothIterations; ++i)
        meanCurvatureStep(tracker, i + 1 < params.smoothIterations ? 0 : kTrackNormalizations);
      // The erosion: whole voxels as tracked steps, the rest (0.82 voxel at the defaults) as a
      // plain shift of the just re-tracked distance field, as for averaged positions (the band
      // keeps 2.2 voxels inside). Two sweeps fewer; measured on the 98k dam-break frame: mean
      // vertex shift 0.02 voxel, volume -0.1 %, 20 % less CPU (docs/surface.md, "Session 4").
      const double erosion = dilation + volumeErosion;
      const double tracked = std::floor(erosion / voxel + 1e-6) * voxel;
      if (tracked > 0.0) offset(tracked, false);
      if (erosion - tracked > 0.0) offset(erosion - tracked, true);
    } else {
      // Averaged spheres put a flat face a full radius beyond the outer particle centres (the
      // mean position just outside a face is the outer layer's; measured: the top of a 16^3
      // block at 16.5 dp, volume 1.18 N dp^3); the fluid's face is dp/2 beyond them.
      // A plain shift of the values, no re-tracking: the field is already a distance after the
      // normalisation, a shift keeps it one, and the band only grows asymmetric (r - dp/2 = one
      // voxel at the defaults: 4 voxels outside, 2 inside, enough for the mesh and its normals).
      // Measured: the same meshes as a tracked offset, for 22% less CPU time on the 100k splash.
      offset(std::max(0.0, radius - 0.5 * dp), true);
    }
  }
  stampDrops(*grid, drops,
             std::cbrt(3.0 / (4.0 * std::numbers::pi)) * dp + kDropMeshAllowance * voxel);
  st.particlesRasterized += drops.size();
  st.activeVoxels = grid->activeVoxelCount();
  st.smoothSeconds = since(t0);
  if (vdbPath) writeVdb(*vdbPath, grid);  // counted in neither stage: it is I/O
  t0 = Clock::now();

  if (params.adaptivity > 0.0 || params.mesher == Mesher::OpenVdb) {
    meshOpenVdb(*grid, params.adaptivity, mesh);
  } else {
    detail::meshZeroCrossing(*grid, mesh);
  }
  // A vertex on a flat spot of the field (a crease where two fronts meet) has no gradient: fall
  // back to its area-weighted face normal. Serial, so the sums are deterministic.
  if (std::any_of(mesh.normals.begin(), mesh.normals.end(),
                  [](const Eigen::Vector3f& n) { return n.isZero(); })) {
    std::vector<Eigen::Vector3f> faceSum(mesh.vertices.size(), Eigen::Vector3f::Zero());
    for (const auto& t : mesh.triangles) {
      const Eigen::Vector3f& a = mesh.vertices[t[0]];
      const Eigen::Vector3f n = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
      for (std::uint32_t v : t)
        faceSum[v] += n;
    }
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
      if (mesh.normals[i].isZero()) mesh.normals[i] = faceSum[i].normalized();
    }
  }
  st.triangles = mesh.triangles.size();
  st.meshSeconds = since(t0);
  return mesh;
}

}  // namespace

render::Mesh reconstructSurface(const sim::ParticleFrame& frame, const SurfaceParams& params,
                                SurfaceStats* stats) {
  return reconstruct(frame, params, stats, nullptr);
}

render::Mesh reconstructSurface(const sim::ParticleFrame& frame, const SurfaceParams& params,
                                SurfaceStats* stats, const std::filesystem::path& vdbPath) {
  return reconstruct(frame, params, stats, &vdbPath);
}

}  // namespace sluice::surface
