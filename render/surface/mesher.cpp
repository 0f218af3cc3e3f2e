// Sluice's own uniform mesher of a level set's zero crossing, and the vertex normals of a mesh
// on a level set (see mesher.h).

#include "render/surface/mesher.h"

#include <openvdb/tools/Interpolation.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <numeric>
#include <stdexcept>

#include "render/surface/leaf_window.h"

namespace sluice::surface::detail {
namespace {

using Tree = openvdb::FloatTree;
using FloatLeaf = Tree::LeafNodeType;
using Accessor = openvdb::tree::ValueAccessor<const Tree>;
/// The block of values a region's cells and vertex normals read: local coordinates -1 .. 9. The
/// cells of a region are those whose lowest corner lies in it (0 .. 7); the quads of its edges
/// reach the cells at -1, its upper faces the cells at 8; the normals' samples reach -1 .. 9.
constexpr int kLo = 1;
using Window = LeafBlock<kLo, 2, 3>;
constexpr int kSide = Window::kSide;

// Numbering. A cell's corner (dx, dy, dz) is corner dx * 4 + dy * 2 + dz, and bit that of the
// cell's sign configuration (set: inside). The cell's edge along axis t whose coordinates along
// the other two axes (in axis order) are (u, v) is edge t * 4 + u * 2 + v. Face 2 a + s is the
// face at coordinate s along axis a.

int cornerId(const int c[3]) {
  return c[0] * 4 + c[1] * 2 + c[2];
}
int edgeId(int t, const int c[3]) {
  const int u = c[t == 0 ? 1 : 0], v = c[t == 2 ? 1 : 2];
  return t * 4 + u * 2 + v;
}
void cornerCoords(int id, int c[3]) {
  c[0] = id >> 2;
  c[1] = (id >> 1) & 1;
  c[2] = id & 1;
}

/// The cells' topology for every sign configuration and every decision of its ambiguous faces.
struct Tables {
  std::uint8_t edgeCorners[12][2];  ///< the edge's ends, the lower first
  std::uint8_t faceCorners[6][4];   ///< around the face
  std::uint8_t faceEdges[6][4];     ///< faceEdges[f][k] joins faceCorners[f][k] and [k + 1]
  std::uint8_t ambiguous[256];      ///< bit f: face f's corners alternate in sign
  /// groups[config * 64 + decisions][e]: the patch (1-based) edge e's crossing belongs to, 0 if
  /// the edge does not cross; [12]: the number of patches. Decision bit f set: ambiguous face f
  /// joins its inside corners (its contour cuts off the outside ones).
  std::vector<std::array<std::uint8_t, 13>> groups;

  Tables() : groups(256 * 64) {
    for (int e = 0; e < 12; ++e) {
      const int t = e / 4;
      int c[3];
      c[t == 0 ? 1 : 0] = (e >> 1) & 1;
      c[t == 2 ? 1 : 2] = e & 1;
      c[t] = 0;
      edgeCorners[e][0] = static_cast<std::uint8_t>(cornerId(c));
      c[t] = 1;
      edgeCorners[e][1] = static_cast<std::uint8_t>(cornerId(c));
    }
    static constexpr int kAround[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
    for (int f = 0; f < 6; ++f) {
      const int a = f / 2, b = a == 0 ? 1 : 0, d = a == 2 ? 1 : 2;
      for (int k = 0; k < 4; ++k) {
        int c[3];
        c[a] = f % 2;
        c[b] = kAround[k][0];
        c[d] = kAround[k][1];
        faceCorners[f][k] = static_cast<std::uint8_t>(cornerId(c));
        const int t = kAround[(k + 1) % 4][0] != kAround[k][0] ? b : d;
        faceEdges[f][k] = static_cast<std::uint8_t>(edgeId(t, c));
      }
    }
    for (int config = 0; config < 256; ++config) {
      const auto in = [&](int corner) { return (config >> corner) & 1; };
      ambiguous[config] = 0;
      for (int f = 0; f < 6; ++f) {
        const auto& q = faceCorners[f];
        if (in(q[0]) == in(q[2]) && in(q[1]) == in(q[3]) && in(q[0]) != in(q[1]))
          ambiguous[config] |= static_cast<std::uint8_t>(1 << f);
      }
      for (int decisions = 0; decisions < 64; ++decisions) {
        // The patches are the cycles of the faces' contour segments; a union-find over the
        // crossing edges joins the two ends of every segment.
        int parent[12];
        std::iota(parent, parent + 12, 0);
        const auto find = [&](int e) {
          while (parent[e] != e)
            e = parent[e];
          return e;
        };
        const auto join = [&](int e, int g) { parent[find(e)] = find(g); };
        bool crossing[12];
        for (int e = 0; e < 12; ++e)
          crossing[e] = in(edgeCorners[e][0]) != in(edgeCorners[e][1]);
        for (int f = 0; f < 6; ++f) {
          const auto& fe = faceEdges[f];
          int cross[4], n = 0;
          for (int k = 0; k < 4; ++k)
            if (crossing[fe[k]]) cross[n++] = fe[k];
          if (n == 2) join(cross[0], cross[1]);
          if (n != 4) continue;
          // A segment cuts off each inside corner (the inside corners apart) or each outside one
          // (joined); corner k lies between the face's edges k - 1 and k.
          const int cutInside = ((decisions >> f) & 1) ? 0 : 1;
          for (int k = 0; k < 4; ++k)
            if (in(faceCorners[f][k]) == cutInside) join(fe[(k + 3) % 4], fe[k]);
        }
        auto& g = groups[config * 64 + decisions];
        g.fill(0);
        int label[12] = {}, patches = 0;
        for (int e = 0; e < 12; ++e) {
          if (!crossing[e]) continue;
          const int r = find(e);
          if (!label[r]) label[r] = ++patches;
          g[e] = static_cast<std::uint8_t>(label[r]);
        }
        g[12] = static_cast<std::uint8_t>(patches);
      }
    }
  }
};

const Tables& tables() {
  static const Tables t;
  return t;
}

int floorInt(double v) {
  const int i = static_cast<int>(v);
  return i - (v < i ? 1 : 0);
}

/// The unit gradient at `p` (index space, in the leaf at `origin` or on its faces) from the
/// window around that leaf: along each axis the difference of the trilinear samples half a voxel
/// either side (the samples openvdb::tools::BoxSampler takes), evaluated in float as the
/// difference of the bilinear interpolations in the three voxel planes around them; zero where the
/// gradient is.
Eigen::Vector3f windowNormal(const Window& window, const openvdb::Vec3d& p,
                             const openvdb::Coord& origin) {
  const double local[3] = {p[0] - origin.x(), p[1] - origin.y(), p[2] - origin.z()};
  int at[3], below[3];
  float frac[3], fracBelow[3];
  for (int a = 0; a < 3; ++a) {
    at[a] = floorInt(local[a]);
    frac[a] = static_cast<float>(local[a] - at[a]);
    below[a] = floorInt(local[a] - 0.5);
    fracBelow[a] = static_cast<float>(local[a] - 0.5 - below[a]);
  }
  static constexpr int kStride[3] = {kSide * kSide, kSide, 1};
  const auto lerp = [](float x, float y, float w) { return x + (y - x) * w; };
  float n[3];
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, d = (a + 2) % 3;
    const int sb = kStride[b], sd = kStride[d];
    int i[3];
    i[a] = below[a];
    i[b] = at[b];
    i[d] = at[d];
    const float* v = window.data() + Window::at(i[0], i[1], i[2]);
    float plane[3];
    for (int k = 0; k < 3; ++k, v += kStride[a])
      plane[k] = lerp(lerp(v[0], v[sb], frac[b]), lerp(v[sd], v[sb + sd], frac[b]), frac[d]);
    n[a] = lerp(plane[1] - plane[0], plane[2] - plane[1], fracBelow[a]);
  }
  const float len2 = n[0] * n[0] + n[1] * n[1] + n[2] * n[2];
  if (!(len2 > 0.0f)) return Eigen::Vector3f::Zero();
  const float inv = 1.0f / std::sqrt(len2);
  return Eigen::Vector3f(n[0] * inv, n[1] * inv, n[2] * inv);
}

/// A cell's sign configuration, its faces' decisions and its patches.
struct Cell {
  std::uint8_t config = 0;
  std::uint8_t decisions = 0;
  const std::array<std::uint8_t, 13>* groups = nullptr;
  int patches() const { return (*groups)[12]; }
};

/// The cells a region reads: its own (0 .. 7), the ones below it that share its edges' quads
/// (-1), and the ones above whose faces it shares (8).
constexpr int kCellSide = 10;

/// A region's values, their signs and its crossed cells.
struct Block {
  Window window;
  /// Bit z + kLo of row (x + kLo) * kSide + y + kLo: the corner (x, y, z) is inside.
  std::uint16_t rows[kSide * kSide];
  /// The cells -1 .. 8 the surface crosses (the others are not set).
  Cell cells[kCellSide * kCellSide * kCellSide];

  /// The inside bits of the corners (x, y, -kLo ..), bit z + kLo.
  unsigned rawRow(int x, int y) const { return rows[(x + kLo) * kSide + y + kLo]; }
  /// The inside bits of the corners (x, y, 0 ..), bit z.
  unsigned row(int x, int y) const { return rawRow(x, y) >> kLo; }
  float value(int x, int y, int z) const { return window.data()[Window::at(x, y, z)]; }
  int config(int x, int y, int z) const {
    int c = 0;
    for (int dx = 0; dx < 2; ++dx)
      for (int dy = 0; dy < 2; ++dy) {
        const unsigned r = rawRow(x + dx, y + dy) >> (z + kLo);
        c |= int(r & 1) << (dx * 4 + dy * 2) | int((r >> 1) & 1) << (dx * 4 + dy * 2 + 1);
      }
    return c;
  }
  const Cell& cell(int x, int y, int z) const {
    return cells[((x + 1) * kCellSide + y + 1) * kCellSide + z + 1];
  }
  Cell& cell(int x, int y, int z) {
    return cells[((x + 1) * kCellSide + y + 1) * kCellSide + z + 1];
  }
};

/// The asymptotic decider on the ambiguous faces `amb` of the cell at (x, y, z): bit f set where
/// the bilinear interpolant joins the face's inside corners (its saddle is inside), that is where
/// the product of the inside diagonal's values exceeds the outside one's. The products are exact
/// in double, so both cells sharing the face decide it alike.
int asymptotic(const Tables& t, const Block& b, int x, int y, int z, int amb) {
  int d = 0;
  for (; amb; amb &= amb - 1) {
    const int f = std::countr_zero(unsigned(amb));
    double w[4];
    for (int k = 0; k < 4; ++k) {
      int c[3];
      cornerCoords(t.faceCorners[f][k], c);
      w[k] = b.value(x + c[0], y + c[1], z + c[2]);
    }
    const double p02 = w[0] * w[2], p13 = w[1] * w[3];
    if (w[0] < 0.0 ? p02 > p13 : p13 > p02) d |= 1 << f;
  }
  return d;
}

/// The mask of the cells (x, y, z0 ..) with corners on both sides, bit z - z0, from the four
/// corner rows shifted to z0.
unsigned mixedCells(unsigned r00, unsigned r01, unsigned r10, unsigned r11) {
  unsigned all = r00 & r01 & r10 & r11, any = r00 | r01 | r10 | r11;
  all &= all >> 1;
  any |= any >> 1;
  return any & ~all;
}

/// Gathers the region at `origin` into `b`: values, signs, and the crossed cells' topology;
/// `below` false, only the region and what lies above it (its cells 0 .. 8).
void gatherBlock(const Tables& t, const openvdb::Coord& origin, Accessor& acc, Block& b,
                 bool below) {
  b.window.gather(origin, acc, below);
  const float* w = b.window.data();
  for (int r = 0; r < kSide * kSide; ++r) {
    unsigned bits = 0;
    for (int z = 0; z < kSide; ++z)
      bits |= unsigned(w[r * kSide + z] < 0.0f) << z;
    b.rows[r] = static_cast<std::uint16_t>(bits);
  }
  const int first = below ? -1 : 0;
  for (int x = first; x < kCellSide - 1; ++x)
    for (int y = first; y < kCellSide - 1; ++y) {
      const int s = kLo + first;  // rows shifted so that bit 0 is z = first
      unsigned mixed = mixedCells(b.rawRow(x, y) >> s, b.rawRow(x, y + 1) >> s,
                                  b.rawRow(x + 1, y) >> s, b.rawRow(x + 1, y + 1) >> s) &
                       ((1u << (kCellSide - 1 - first)) - 1);
      for (; mixed; mixed &= mixed - 1) {
        const int z = std::countr_zero(mixed) + first;
        Cell& c = b.cell(x, y, z);
        c.config = static_cast<std::uint8_t>(b.config(x, y, z));
        const int amb = t.ambiguous[c.config];
        c.decisions = static_cast<std::uint8_t>(amb ? asymptotic(t, b, x, y, z, amb) : 0);
        c.groups = &t.groups[c.config * 64 + c.decisions];
      }
    }
}

/// Whether the four edges of face f lie in one patch of the cell.
bool onePatch(const Tables& t, const Cell& c, int f) {
  const auto& g = *c.groups;
  const auto& e = t.faceEdges[f];
  return g[e[0]] == g[e[1]] && g[e[0]] == g[e[2]] && g[e[0]] == g[e[3]];
}

/// The upper faces (bit n: along axis n) of the cell at (x, y, z) where it and the cell above
/// each put both of the face's contour segments into one patch: the two patches would share two
/// edges of the dual mesh, so one of the segments gets a vertex of its own (see splitSegment).
int splitFaces(const Tables& t, const Block& b, const Cell& c, int x, int y, int z) {
  int upper = t.ambiguous[c.config] & 0b101010;
  int split = 0;
  for (; upper; upper &= upper - 1) {
    const int f = std::countr_zero(unsigned(upper)), n = f / 2;
    if (!onePatch(t, c, f)) continue;
    int u[3] = {x, y, z};
    ++u[n];
    if (onePatch(t, b.cell(u[0], u[1], u[2]), f - 1)) split |= 1 << n;
  }
  return split;
}

/// The number of set bits of a byte (std::popcount is a library call on the x86-64 baseline).
int bits8(unsigned v) {
  static constexpr auto kTable = [] {
    std::array<std::uint8_t, 256> table{};
    for (int i = 0; i < 256; ++i)
      table[i] = static_cast<std::uint8_t>((i & 1) + ((i >> 1) & 1) + ((i >> 2) & 1) +
                                           ((i >> 3) & 1) + ((i >> 4) & 1) + ((i >> 5) & 1) +
                                           ((i >> 6) & 1) + ((i >> 7) & 1));
    return table;
  }();
  return kTable[v & 0xFFu];
}

/// Whether position j (0 .. 3) of face f's edges (in the lower cell's numbering) lies on the face's
/// segment that gets the extra vertex: the one through faceEdges[f][0].
bool splitSegment(const Tables& t, const Cell& lower, int f, int j) {
  const int cutInside = ((lower.decisions >> f) & 1) ? 0 : 1;
  const bool corner0Cut = ((lower.config >> t.faceCorners[f][0]) & 1) == cutInside;
  return j == 0 || j == (corner0Cut ? 3 : 1);
}

std::uint64_t regionKey(const openvdb::Coord& o) {
  constexpr std::int64_t kBias = std::int64_t(1) << 20;
  return std::uint64_t((o.x() >> 3) + kBias) << 42 | std::uint64_t((o.y() >> 3) + kBias) << 21 |
         std::uint64_t((o.z() >> 3) + kBias);
}
openvdb::Coord regionOrigin(std::uint64_t key) {
  constexpr std::int64_t kBias = std::int64_t(1) << 20, kMask = (std::int64_t(1) << 21) - 1;
  return openvdb::Coord(int((std::int64_t(key >> 42) & kMask) - kBias) * 8,
                        int((std::int64_t(key >> 21) & kMask) - kBias) * 8,
                        int((std::int64_t(key) & kMask) - kBias) * 8);
}

/// Offsets of the region's negative neighbours: bit 0 -x, bit 1 -y, bit 2 -z.
openvdb::Coord below(const openvdb::Coord& o, int bits) {
  return o.offsetBy(bits & 1 ? -8 : 0, bits & 2 ? -8 : 0, bits & 4 ? -8 : 0);
}

}  // namespace

void meshZeroCrossing(const openvdb::FloatGrid& grid, render::Mesh& mesh, MesherStats* stats) {
  const Tables& t = tables();
  const Tree& tree = grid.tree();
  const openvdb::math::Transform& xf = grid.transform();
  mesh = render::Mesh{};
  double seconds[5];
  auto lapStart = std::chrono::steady_clock::now();
  const auto lap = [&](int step) {
    const auto now = std::chrono::steady_clock::now();
    seconds[step] = std::chrono::duration<double>(now - lapStart).count();
    lapStart = now;
  };

  // Regions: every leaf, and every tile block just below one (a cell there can have corners in
  // the leaf). A tile block is listed by the first leaf above it (in the order of the offsets).
  openvdb::tree::LeafManager<const Tree> leafs(tree);
  const std::size_t nLeafs = leafs.leafCount();
  std::vector<std::uint64_t> keys(nLeafs * 8, 0);
  constexpr std::uint64_t kNone = std::numeric_limits<std::uint64_t>::max();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nLeafs, 256), [&](const auto& r) {
    Accessor acc(tree);
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const openvdb::Coord o = leafs.leaf(i).origin();
      keys[i * 8] = regionKey(o);
      for (int k = 1; k < 8; ++k) {
        const openvdb::Coord n = below(o, k);
        std::uint64_t key = kNone;
        if (!acc.probeConstLeaf(n)) {
          // The first of n's upper neighbours (offsets 1 .. 7) that is a leaf owns it.
          int owner = 1;
          for (; owner < 8; ++owner)
            if (acc.probeConstLeaf(
                    n.offsetBy(owner & 1 ? 8 : 0, owner & 2 ? 8 : 0, owner & 4 ? 8 : 0)))
              break;
          if (owner == k) key = regionKey(n);
        }
        keys[i * 8 + k] = key;
      }
    }
  });
  keys.erase(std::remove(keys.begin(), keys.end(), kNone), keys.end());
  tbb::parallel_sort(keys.begin(), keys.end());
  const std::size_t nRegions = keys.size();
  const auto regionOf = [&](const openvdb::Coord& o) {
    const auto it = std::lower_bound(keys.begin(), keys.end(), regionKey(o));
    if (it == keys.end() || *it != regionKey(o))
      throw std::logic_error("meshZeroCrossing: a crossing cell outside every region");
    return static_cast<std::size_t>(it - keys.begin());
  };

  lap(0);
  const auto regionAt = [&](const openvdb::Coord& origin, int dx, int dy, int dz) {
    return regionOf(origin.offsetBy(8 * dx, 8 * dy, 8 * dz));
  };

  // Pass 1: per region, the first vertex of each of its cells (from the region's first), and the
  // number of its vertices (a cell's patches, then one per split upper face) and of the quads of
  // the crossing edges it owns (those from its corners 0 .. 7 up). A quad becomes two triangles,
  // and one more for each of its edges across a split face: counted for the region that owns the
  // edge, which may lie above this one.
  std::vector<std::uint64_t> vertexBase(nRegions + 1, 0), triangleBase(nRegions + 1, 0);
  std::vector<std::atomic<std::uint32_t>> extraTriangles(nRegions);
  std::vector<std::unique_ptr<std::uint16_t[]>> cellFirst(nRegions);
  std::atomic<std::size_t> ambiguousCells{0}, splitFaceCount{0};
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nRegions, 16), [&](const auto& r) {
    Accessor acc(tree);
    auto block = std::make_unique<Block>();
    std::uint16_t first[512];
    for (std::size_t ri = r.begin(); ri < r.end(); ++ri) {
      const openvdb::Coord origin = regionOrigin(keys[ri]);
      gatherBlock(t, origin, acc, *block, false);
      unsigned vertices = 0, quads = 0, ambiguous = 0, split = 0;
      for (int x = 0; x < 8; ++x)
        for (int y = 0; y < 8; ++y) {
          const unsigned r00 = block->row(x, y), r01 = block->row(x, y + 1),
                         r10 = block->row(x + 1, y), r11 = block->row(x + 1, y + 1);
          quads += bits8(r00 ^ r10) + bits8(r00 ^ r01) + bits8(r00 ^ (r00 >> 1));
          const unsigned mixed = mixedCells(r00, r01, r10, r11) & 0xFFu;
          for (int z = 0; z < 8; ++z) {
            first[x * 64 + y * 8 + z] = static_cast<std::uint16_t>(vertices);
            if (!((mixed >> z) & 1)) continue;
            const Cell& c = block->cell(x, y, z);
            vertices += c.patches();
            if (!t.ambiguous[c.config]) continue;
            ++ambiguous;
            for (int faces = splitFaces(t, *block, c, x, y, z); faces; faces &= faces - 1) {
              const int n = std::countr_zero(unsigned(faces)), f = 2 * n + 1;
              ++vertices;
              ++split;
              for (int j = 0; j < 4; ++j) {
                if (!splitSegment(t, c, f, j)) continue;
                int lo[3];
                cornerCoords(t.edgeCorners[t.faceEdges[f][j]][0], lo);
                const int ex = x + lo[0], ey = y + lo[1], ez = z + lo[2];
                const std::size_t owner =
                    ex < 8 && ey < 8 && ez < 8 ? ri : regionAt(origin, ex / 8, ey / 8, ez / 8);
                ++extraTriangles[owner];
              }
            }
          }
        }
      vertexBase[ri + 1] = vertices;
      triangleBase[ri + 1] = 2 * std::uint64_t(quads);
      if (vertices) {
        cellFirst[ri] = std::make_unique<std::uint16_t[]>(512);
        std::copy_n(first, 512, cellFirst[ri].get());
      }
      if (ambiguous) ambiguousCells += ambiguous;
      if (split) splitFaceCount += split;
    }
  });
  for (std::size_t ri = 0; ri < nRegions; ++ri)
    triangleBase[ri + 1] += extraTriangles[ri];
  std::partial_sum(vertexBase.begin(), vertexBase.end(), vertexBase.begin());
  std::partial_sum(triangleBase.begin(), triangleBase.end(), triangleBase.begin());
  lap(1);
  const std::uint64_t nVertices = vertexBase[nRegions];
  // Below the largest index, which marks a quad's second slot in pass 2.
  constexpr std::uint32_t kQuad = std::numeric_limits<std::uint32_t>::max();
  if (nVertices >= kQuad) throw std::length_error("meshZeroCrossing: 2^32 vertices or more");
  mesh.vertices.resize(nVertices);
  mesh.normals.resize(nVertices);
  mesh.triangles.resize(triangleBase[nRegions]);

  lap(2);
  // The vertex of a point in index space, from the region's window.
  const auto place = [&](const Block& block, const openvdb::Vec3d& p, const openvdb::Coord& origin,
                         std::uint64_t at) {
    const openvdb::Vec3d w = xf.indexToWorld(p);
    mesh.vertices[at] = Eigen::Vector3f(float(w.x()), float(w.y()), float(w.z()));
    mesh.normals[at] = windowNormal(block.window, p, origin);
  };
  // The crossing of edge e of the cell at (x, y, z), in the cell's coordinates.
  const auto crossing = [&](const Block& block, int x, int y, int z, int e) {
    int c0[3];
    cornerCoords(t.edgeCorners[e][0], c0);
    const int axis = e / 4;
    int c1[3] = {c0[0], c0[1], c0[2]};
    c1[axis] = 1;
    const double v0 = block.value(x + c0[0], y + c0[1], z + c0[2]);
    const double v1 = block.value(x + c1[0], y + c1[1], z + c1[2]);
    openvdb::Vec3d p(c0[0], c0[1], c0[2]);
    p[axis] = (0.0 - v0) / (v1 - v0);
    return p;
  };

  // Pass 2: the vertices and their normals, and each crossing edge's polygon (counter-clockwise
  // seen from outside) at its place: a quad as its four vertices in the slots of its two
  // triangles (the second marked kQuad, split in pass 3), a polygon with split faces as a fan.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nRegions, 16), [&](const auto& r) {
    Accessor acc(tree);
    auto block = std::make_unique<Block>();
    for (std::size_t ri = r.begin(); ri < r.end(); ++ri) {
      if (vertexBase[ri + 1] == vertexBase[ri] && triangleBase[ri + 1] == triangleBase[ri])
        continue;
      const openvdb::Coord origin = regionOrigin(keys[ri]);
      gatherBlock(t, origin, acc, *block, true);
      const openvdb::Vec3d o(origin.x(), origin.y(), origin.z());
      // The vertices of the region's cells.
      for (int x = 0; x < 8; ++x)
        for (int y = 0; y < 8; ++y) {
          const unsigned r00 = block->row(x, y), r01 = block->row(x, y + 1),
                         r10 = block->row(x + 1, y), r11 = block->row(x + 1, y + 1);
          for (unsigned mixed = mixedCells(r00, r01, r10, r11) & 0xFFu; mixed; mixed &= mixed - 1) {
            const int z = std::countr_zero(mixed);
            const Cell& c = block->cell(x, y, z);
            const auto& g = *c.groups;
            openvdb::Vec3d sum[4] = {openvdb::Vec3d(0.0), openvdb::Vec3d(0.0), openvdb::Vec3d(0.0),
                                     openvdb::Vec3d(0.0)};
            int count[4] = {0, 0, 0, 0};
            for (int e = 0; e < 12; ++e) {
              if (!g[e]) continue;
              sum[g[e] - 1] += crossing(*block, x, y, z, e);
              ++count[g[e] - 1];
            }
            const openvdb::Vec3d cell = o + openvdb::Vec3d(x, y, z);
            std::uint64_t v = vertexBase[ri] + cellFirst[ri][x * 64 + y * 8 + z];
            for (int k = 0; k < c.patches(); ++k)
              place(*block, sum[k] / double(count[k]) + cell, origin, v++);
            if (!t.ambiguous[c.config]) continue;
            // The extra vertices: the middle of the split segment's two crossings.
            for (int faces = splitFaces(t, *block, c, x, y, z); faces; faces &= faces - 1) {
              const int f = 2 * std::countr_zero(unsigned(faces)) + 1;
              openvdb::Vec3d mid(0.0);
              for (int j = 0; j < 4; ++j)
                if (splitSegment(t, c, f, j)) mid += crossing(*block, x, y, z, t.faceEdges[f][j]);
              place(*block, 0.5 * mid + cell, origin, v++);
            }
          }
        }
      // The polygons of the region's crossing edges.
      std::size_t regionBelow[8];
      bool looked[8] = {true, false, false, false, false, false, false, false};
      regionBelow[0] = ri;
      const auto vertexOf = [&](const int cell[3], int group) -> std::uint64_t {
        const int side = (cell[0] < 0 ? 1 : 0) | (cell[1] < 0 ? 2 : 0) | (cell[2] < 0 ? 4 : 0);
        if (!looked[side]) {
          regionBelow[side] = regionOf(below(origin, side));
          looked[side] = true;
        }
        const std::size_t rj = regionBelow[side];
        if (!cellFirst[rj])
          throw std::logic_error("meshZeroCrossing: a crossing edge without its patch");
        const int local = (cell[0] & 7) * 64 + (cell[1] & 7) * 8 + (cell[2] & 7);
        return vertexBase[rj] + cellFirst[rj][local] + group;
      };
      std::uint64_t slot = triangleBase[ri];
      for (int x = 0; x < 8; ++x)
        for (int y = 0; y < 8; ++y) {
          const unsigned r00 = block->row(x, y);
          const unsigned along[3] = {(r00 ^ block->row(x + 1, y)) & 0xFFu,
                                     (r00 ^ block->row(x, y + 1)) & 0xFFu,
                                     (r00 ^ (r00 >> 1)) & 0xFFu};
          for (int a = 0; a < 3; ++a)
            for (unsigned bits = along[a]; bits; bits &= bits - 1) {
              const int z = std::countr_zero(bits);
              const int b = (a + 1) % 3, c = (a + 2) % 3;
              // The four cells around the edge, counter-clockwise seen from up the axis.
              static constexpr int kAround[4][2] = {{-1, -1}, {0, -1}, {0, 0}, {-1, 0}};
              int cells[4][3], edges[4];
              const Cell* topo[4];
              for (int k = 0; k < 4; ++k) {
                int* cell = cells[k];
                cell[0] = x, cell[1] = y, cell[2] = z;
                cell[b] += kAround[k][0];
                cell[c] += kAround[k][1];
                int ec[3];
                ec[a] = 0;
                ec[b] = -kAround[k][0];
                ec[c] = -kAround[k][1];
                edges[k] = edgeId(a, ec);
                topo[k] = &block->cell(cell[0], cell[1], cell[2]);
              }
              std::uint32_t poly[8];
              int n = 0, firstExtra = -1;
              for (int k = 0; k < 4; ++k) {
                const int group = (*topo[k]->groups)[edges[k]];
                if (group == 0) throw std::logic_error("meshZeroCrossing: an edge off its patch");
                poly[n++] = static_cast<std::uint32_t>(vertexOf(cells[k], group - 1));
                // The face between cells k and k + 1: across axis b (k = 0, 2) or c (k = 1, 3);
                // the lower cell is the one at -1 along that axis.
                const int next = (k + 1) % 4, axis = (k % 2 == 0) ? b : c, f = 2 * axis + 1;
                const int lower = cells[k][axis] < cells[next][axis] ? k : next;
                const Cell& lc = *topo[lower];
                if (!((t.ambiguous[lc.config] >> f) & 1)) continue;
                const int* lcell = cells[lower];
                const int faces = splitFaces(t, *block, lc, lcell[0], lcell[1], lcell[2]);
                if (!((faces >> axis) & 1)) continue;
                int j = 0;
                while (t.faceEdges[f][j] != edges[lower])
                  ++j;
                if (!splitSegment(t, lc, f, j)) continue;
                const int rank = bits8(unsigned(faces) & ((1u << axis) - 1));
                if (firstExtra < 0) firstExtra = n;
                poly[n++] = static_cast<std::uint32_t>(vertexOf(lcell, lc.patches() + rank));
              }
              // The edge's lower end inside: the surface faces up the axis, the order above;
              // else reversed.
              if (!((r00 >> z) & 1)) {
                std::reverse(poly, poly + n);
                if (firstExtra >= 0) firstExtra = n - 1 - firstExtra;
              }
              auto* out = &mesh.triangles[slot];
              if (n == 4) {
                out[0] = {poly[0], poly[1], poly[2]};
                out[1] = {poly[3], kQuad, kQuad};
              } else {
                // A fan from an extra vertex, which lies between two of the patches' vertices.
                std::rotate(poly, poly + firstExtra, poly + n);
                for (int k = 1; k + 1 < n; ++k)
                  out[k - 1] = {poly[0], poly[k], poly[k + 1]};
              }
              slot += n - 2;
            }
        }
      if (slot != triangleBase[ri + 1])
        throw std::logic_error("meshZeroCrossing: the triangles do not fill their slots");
    }
  });

  lap(3);
  // Pass 3: each quad into two triangles along its shorter diagonal (a rule of the geometry
  // alone, as deterministic as the points), region by region (a region's slots are its own).
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nRegions, 64), [&](const auto& r) {
    for (std::size_t s = triangleBase[r.begin()]; s < triangleBase[r.end()];) {
      auto* slot = &mesh.triangles[s];
      if (s + 1 == triangleBase[r.end()] || slot[1][1] != kQuad) {
        ++s;
        continue;
      }
      const std::uint32_t q0 = slot[0][0], q1 = slot[0][1], q2 = slot[0][2], q3 = slot[1][0];
      const float d02 = (mesh.vertices[q0] - mesh.vertices[q2]).squaredNorm();
      const float d13 = (mesh.vertices[q1] - mesh.vertices[q3]).squaredNorm();
      if (d02 <= d13) {
        slot[0] = {q0, q1, q2};
        slot[1] = {q0, q2, q3};
      } else {
        slot[0] = {q0, q1, q3};
        slot[1] = {q1, q2, q3};
      }
      s += 2;
    }
  });
  lap(4);
  if (stats) {
    std::copy_n(seconds, 5, stats->seconds);
    stats->regions = nRegions;
    stats->ambiguousCells = ambiguousCells;
    stats->splitFaces = splitFaceCount;
  }
}

void vertexNormals(const openvdb::FloatGrid& grid, const std::vector<openvdb::Vec3s>& points,
                   std::vector<Eigen::Vector3f>& normals) {
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, points.size(), 4096),
      [&](const tbb::blocked_range<std::size_t>& r) {
        Accessor acc(grid.tree());
        const openvdb::math::Transform& xf = grid.transform();
        auto window = std::make_unique<Window>();
        openvdb::Coord windowOrigin(std::numeric_limits<int>::max());
        for (std::size_t i = r.begin(); i < r.end(); ++i) {
          const openvdb::Vec3d p = xf.worldToIndex(openvdb::Vec3d(points[i]));
          const openvdb::Coord origin =
              openvdb::Coord(static_cast<int>(std::floor(p[0])), static_cast<int>(std::floor(p[1])),
                             static_cast<int>(std::floor(p[2]))) &
              ~7;
          bool dense = origin == windowOrigin;
          if (!dense) {
            if (const FloatLeaf* leaf = acc.probeConstLeaf(origin)) {
              window->gather(*leaf, acc);
              windowOrigin = origin;
              dense = true;
            }
          }
          if (dense) {
            normals[i] = windowNormal(*window, p, origin);
            continue;
          }
          openvdb::Vec3d n;
          for (int a = 0; a < 3; ++a) {
            openvdb::Vec3d e(0.0);
            e[a] = 0.5;
            n[a] = openvdb::tools::BoxSampler::sample(acc, p + e) -
                   openvdb::tools::BoxSampler::sample(acc, p - e);
          }
          const double len = n.length();
          normals[i] =
              len > 0 ? Eigen::Vector3f(float(n.x() / len), float(n.y() / len), float(n.z() / len))
                      : Eigen::Vector3f::Zero();
        }
      });
}

}  // namespace sluice::surface::detail
