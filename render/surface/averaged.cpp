// Zhu & Bridson 2005 averaged spheres (see averaged.h).

#include "render/surface/averaged.h"

#include <openvdb/points/PointConversion.h>
#include <openvdb/points/PointRasterizeSDF.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <utility>

#include "render/surface/leaf_bins.h"
#include "render/surface/poly6.h"

namespace sluice::surface::detail {
namespace {

using Leaf = openvdb::FloatGrid::TreeType::LeafNodeType;

/// Eight floats (ints) of a z row, as one AVX2 register (two SSE ones on the baseline).
using Row = float __attribute__((vector_size(32)));
using RowMask = std::int32_t __attribute__((vector_size(32)));

/// The kernel sums of one leaf from `count` particles at leaf-local index coordinates (`px`,
/// `py`, `pz`, relative to the leaf origin): for every voxel c of the leaf, `w` = sum of
/// k = (1 - |P - c|^2 / S^2)^3 over the particles closer than S (index units), and `sx`, `sy`,
/// `sz` = sum of k (P - c). Every row within reach of a particle is computed whole as one vector
/// (Row): the voxels of the row outside the particle's z range in the leaf keep their sums (a
/// select, not an added 0, so no sum changes even in its sign of zero), the others add their
/// term; the particles in the given order, so the sums are deterministic. (A loop over the z
/// range vectorised only partly: most rows ran in the scalar remainder.)
SLUICE_VECTOR_CLONES void averagedLeaf(const float* __restrict px, const float* __restrict py,
                                       const float* __restrict pz, std::size_t count, float S,
                                       float* __restrict w, float* __restrict sx,
                                       float* __restrict sy, float* __restrict sz) {
  const float S2 = S * S, invS2 = 1.0f / S2;
  std::fill_n(w, 512, 0.0f);
  std::fill_n(sx, 512, 0.0f);
  std::fill_n(sy, 512, 0.0f);
  std::fill_n(sz, 512, 0.0f);
  const RowMask lane = {0, 1, 2, 3, 4, 5, 6, 7};
  const Row laneF = {0.0f, 1.0f, 2.0f, 3.0f, 4.0f, 5.0f, 6.0f, 7.0f};
  for (std::size_t i = 0; i < count; ++i) {
    const float Px = px[i], Py = py[i], Pz = pz[i];
    if (Pz + S < 0.0f || Pz - S > 7.0f) continue;
    const int x0 = std::max(0, static_cast<int>(std::ceil(Px - S)));
    const int x1 = std::min(7, static_cast<int>(std::floor(Px + S)));
    const int y0 = std::max(0, static_cast<int>(std::ceil(Py - S)));
    const int y1 = std::min(7, static_cast<int>(std::floor(Py + S)));
    // The z range of the particle's reach in the leaf, as a lane mask.
    const int z0 = std::max(0, static_cast<int>(std::ceil(Pz - S)));
    const int z1 = std::min(8, static_cast<int>(std::floor(Pz + S)) + 1);
    const RowMask inReach = (lane >= z0) & (lane < z1);
    const Row ez = Pz - laneF, ez2 = ez * ez;
    for (int x = x0; x <= x1; ++x) {
      const float ex = Px - static_cast<float>(x);
      for (int y = y0; y <= y1; ++y) {
        const float ey = Py - static_cast<float>(y);
        const float r2 = ex * ex + ey * ey;
        if (r2 >= S2) continue;
        const int row = x * 64 + y * 8;
        Row a = 1.0f - (r2 + ez2) * invS2;
        a = a < 0.0f ? Row{} : a;  // std::max(a, 0)
        const Row k = a * a * a;
        Row W, X, Y, Z;
        std::memcpy(&W, w + row, sizeof W);
        std::memcpy(&X, sx + row, sizeof X);
        std::memcpy(&Y, sy + row, sizeof Y);
        std::memcpy(&Z, sz + row, sizeof Z);
        W = inReach ? W + k : W;
        X = inReach ? X + k * ex : X;
        Y = inReach ? Y + k * ey : Y;
        Z = inReach ? Z + k * ez : Z;
        std::memcpy(w + row, &W, sizeof W);
        std::memcpy(sx + row, &X, sizeof X);
        std::memcpy(sy + row, &Y, sizeof Y);
        std::memcpy(sz + row, &Z, sizeof Z);
      }
    }
  }
}

}  // namespace

openvdb::FloatGrid::Ptr rasterizeAveragedSpheresOpenVdb(
    const std::vector<Eigen::Vector3f>& positions, double radius, double support, double halfWidth,
    openvdb::math::Transform::Ptr xform) {
  std::vector<openvdb::Vec3f> points(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i)
    points[i] = openvdb::Vec3f(positions[i].x(), positions[i].y(), positions[i].z());
  // The point grid only partitions the points for the neighbour search: voxels one support wide
  // hold a few dozen points each.
  const auto pointXform = openvdb::math::Transform::createLinearTransform(support);
  const auto pointGrid =
      openvdb::points::createPointDataGrid<openvdb::points::NullCodec,
                                           openvdb::points::PointDataGrid>(points, *pointXform);
  return openvdb::points::rasterizeSmoothSpheres<openvdb::points::PointDataGrid>(
      *pointGrid, radius, support, halfWidth, xform);
}

openvdb::FloatGrid::Ptr rasterizeAveragedSpheres(const std::vector<Eigen::Vector3f>& positions,
                                                 double radius, double support, double halfWidth,
                                                 openvdb::math::Transform::Ptr xform) {
  const double dx = xform->voxelSize()[0];
  const float background = static_cast<float>(dx * halfWidth);
  const double S = support / dx;
  // A support over 7 voxels reaches past the 27 leaves around a particle's own: OpenVDB's point
  // tools then (not the default parameters; voxel_ratio below averaging_ratio / 7).
  if (S > 7.0) return rasterizeAveragedSpheresOpenVdb(positions, radius, support, halfWidth, xform);
  auto grid = openvdb::FloatGrid::create(background);
  grid->setTransform(xform);
  grid->setGridClass(openvdb::GRID_LEVEL_SET);
  if (positions.empty()) return grid;
  // Index-space positions, binned by the leaf that holds them.
  const LeafBins bins(positions, *xform->baseMap());
  const std::vector<openvdb::Coord>& leaves = bins.leaves;
  const float R = static_cast<float>(radius / dx);
  std::vector<std::unique_ptr<Leaf>> built(leaves.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.size(), 16), [&](const auto& r) {
    std::vector<float> nx, ny, nz;
    alignas(64) float w[512], sx[512], sy[512], sz[512];
    for (std::size_t l = r.begin(); l < r.end(); ++l) {
      const openvdb::Coord o = leaves[l];
      nx.clear();
      ny.clear();
      nz.clear();
      bins.forEachNear(o, [&](std::uint32_t i) {
        const openvdb::Vec3d& P = bins.centres[i];
        nx.push_back(static_cast<float>(P[0] - o.x()));
        ny.push_back(static_cast<float>(P[1] - o.y()));
        nz.push_back(static_cast<float>(P[2] - o.z()));
      });
      averagedLeaf(nx.data(), ny.data(), nz.data(), nx.size(), static_cast<float>(S), w, sx, sy,
                   sz);
      // Zhu & Bridson's field: the distance to the kernel-weighted mean position less the
      // radius, in world units; no particle in reach is outside (background, inactive), and a
      // value beyond the band is clamped to it and inactive (as rasterizeSmoothSpheres).
      bool any = false;
      for (int i = 0; i < 512; ++i)
        any = any || w[i] > 0.0f;
      if (!any) continue;
      auto leaf = std::make_unique<Leaf>(o, background, false);
      float* data = leaf->buffer().data();
      auto& on = leaf->getValueMask();
      bool active = false;
      for (int i = 0; i < 512; ++i) {
        if (!(w[i] > 0.0f)) continue;
        const double inv = 1.0 / w[i];
        const double mx = sx[i] * inv, my = sy[i] * inv, mz = sz[i] * inv;
        const float d = static_cast<float>(dx * (std::sqrt(mx * mx + my * my + mz * mz) - R));
        if (std::fabs(d) >= background) {
          data[i] = std::copysign(background, d);
        } else {
          data[i] = d;
          on.setOn(i);
          active = true;
        }
      }
      if (active) built[l] = std::move(leaf);
    }
  });
  for (auto& leaf : built)
    if (leaf) grid->tree().addLeaf(leaf.release());
  return grid;
}

}  // namespace sluice::surface::detail
