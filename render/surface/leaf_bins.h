#pragma once
/// @file
/// Internal to sluice::surface: leaf-origin bookkeeping shared by the per-leaf rasterisers of
/// surface.cpp (union of spheres) and averaged.cpp (Zhu & Bridson). Needs only OpenVDB's light
/// math headers (Coord, Vec3), not its trees.

#include <openvdb/math/Coord.h>
#include <openvdb/math/Math.h>
#include <openvdb/math/Vec3.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

namespace sluice::surface::detail {

/// The bounding box of a set of leaf origins in leaf units, grown by `margin` leaves each way, and
/// the rule of both tables below: an array over the box only when it has at most 64 cells per
/// origin plus 2^20 (every frame of a tank), else a sort or a search (spray scattered far).
class LeafBox {
 public:
  LeafBox(const std::vector<openvdb::Coord>& origins, int margin) {
    if (origins.empty()) return;
    mLo = mHi = origins[0];
    for (const auto& o : origins) {
      mLo.minComponent(o);
      mHi.maxComponent(o);
    }
    mLo.offset(-8 * margin);
    mHi.offset(8 * margin);
    for (int a = 0; a < 3; ++a)
      mDims[a] = (std::int64_t(mHi[a]) - mLo[a]) / 8 + 1;
    const std::int64_t cells = mDims[0] * mDims[1] * mDims[2];
    mDense = cells <= std::int64_t(64) * std::int64_t(origins.size()) + (1 << 20);
  }
  bool dense() const { return mDense; }
  std::size_t cells() const { return static_cast<std::size_t>(mDims[0] * mDims[1] * mDims[2]); }
  std::int64_t dim(int a) const { return mDims[a]; }
  bool contains(const openvdb::Coord& o) const {
    for (int a = 0; a < 3; ++a)
      if (o[a] < mLo[a] || o[a] > mHi[a]) return false;
    return true;
  }
  /// The cell of a leaf origin inside the box: ((x * ny) + y) * nz + z in leaf units.
  std::size_t cell(const openvdb::Coord& o) const {
    return static_cast<std::size_t>(
        ((std::int64_t(o.x() - mLo.x()) / 8) * mDims[1] + (o.y() - mLo.y()) / 8) * mDims[2] +
        (o.z() - mLo.z()) / 8);
  }
  /// The leaf origin of cell (i, j, k).
  openvdb::Coord origin(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return mLo.offsetBy(8 * static_cast<int>(i), 8 * static_cast<int>(j), 8 * static_cast<int>(k));
  }

 private:
  openvdb::Coord mLo, mHi;
  std::int64_t mDims[3] = {0, 0, 0};
  bool mDense = false;
};

/// The position of a leaf origin in a sorted list of distinct leaf origins, or -1: a dense table
/// over the list's bounding box (LeafBox) when that box is small, a binary search otherwise.
class LeafTable {
 public:
  explicit LeafTable(const std::vector<openvdb::Coord>& sorted) : mSorted(sorted), mBox(sorted, 0) {
    if (sorted.empty() || !mBox.dense()) return;
    mSlot.assign(mBox.cells(), -1);
    for (std::size_t u = 0; u < sorted.size(); ++u)
      mSlot[mBox.cell(sorted[u])] = static_cast<std::int32_t>(u);
  }
  std::int64_t find(const openvdb::Coord& o) const {
    if (mSorted.empty()) return -1;
    if (mSlot.empty()) {
      const auto it = std::lower_bound(mSorted.begin(), mSorted.end(), o);
      return it != mSorted.end() && *it == o ? it - mSorted.begin() : -1;
    }
    return mBox.contains(o) ? mSlot[mBox.cell(o)] : -1;
  }

 private:
  const std::vector<openvdb::Coord>& mSorted;
  LeafBox mBox;
  std::vector<std::int32_t> mSlot;
};

/// The sorted, distinct leaf origins of the 3 x 3 x 3 leaves around each of `origins` (leaf
/// origins, any order, repeats allowed): a dense bitmap over their bounding box grown by a leaf
/// (LeafBox), read out in Coord's lexicographic order, when the box is small; a sort of the 27
/// neighbours of each otherwise. The same list either way.
inline std::vector<openvdb::Coord> neighbourLeaves(const std::vector<openvdb::Coord>& origins) {
  std::vector<openvdb::Coord> out;
  if (origins.empty()) return out;
  const LeafBox box(origins, 1);
  if (!box.dense()) {
    out.reserve(27 * origins.size());
    for (const auto& o : origins)
      for (int a = -1; a <= 1; ++a)
        for (int b = -1; b <= 1; ++b)
          for (int c = -1; c <= 1; ++c)
            out.push_back(o.offsetBy(8 * a, 8 * b, 8 * c));
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
    return out;
  }
  // Marked separably: the origins, then spread along z, y and x by one leaf each way.
  std::vector<std::uint8_t> on(box.cells(), 0), tmp(on.size(), 0);
  for (const auto& o : origins)
    on[box.cell(o)] = 1;
  for (int axis = 2; axis >= 0; --axis) {
    const std::int64_t n = box.dim(axis);
    const std::int64_t stride = axis == 2 ? 1 : axis == 1 ? box.dim(2) : box.dim(1) * box.dim(2);
    for (std::size_t c = 0; c < on.size(); ++c) {
      const std::int64_t pos = (static_cast<std::int64_t>(c) / stride) % n;
      tmp[c] = on[c] | (pos > 0 ? on[c - stride] : 0) | (pos + 1 < n ? on[c + stride] : 0);
    }
    on.swap(tmp);
  }
  std::size_t c = 0;
  for (std::int64_t i = 0; i < box.dim(0); ++i)
    for (std::int64_t j = 0; j < box.dim(1); ++j)
      for (std::int64_t k = 0; k < box.dim(2); ++k, ++c)
        if (on[c]) out.push_back(box.origin(i, j, k));
  return out;
}

/// Particles binned by the leaf that holds their index-space position: `centres` (index space,
/// from `map`), the bins sorted by (leaf origin, particle), the sorted leaves of the bins'
/// 27-leaf neighbourhoods (every leaf a particle can reach when its reach is under a leaf), and
/// forEachNear, which visits the particles of the 27 bins around a leaf in a fixed order. Shared
/// by the union-of-spheres raster (surface.cpp) and the averaged one (averaged.cpp).
class LeafBins {
 public:
  template <class Map>
  LeafBins(const std::vector<Eigen::Vector3f>& positions, const Map& map)
      : centres(positions.size()), mBins(positions.size()) {
    const std::size_t n = positions.size();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i) {
        const auto& p = positions[i];
        centres[i] = map.applyInverseMap(openvdb::Vec3d(p.x(), p.y(), p.z()));
        const openvdb::Coord c(openvdb::math::Floor(centres[i][0]),
                               openvdb::math::Floor(centres[i][1]),
                               openvdb::math::Floor(centres[i][2]));
        mBins[i] = {c & ~7, static_cast<std::uint32_t>(i)};
      }
    });
    std::sort(mBins.begin(), mBins.end());
    // The distinct bins, each the range mFirst[u] .. mFirst[u + 1] of mBins.
    for (std::size_t i = 0; i < n; ++i) {
      if (i > 0 && mBins[i].first == mBins[i - 1].first) continue;
      mOrigins.push_back(mBins[i].first);
      mFirst.push_back(static_cast<std::uint32_t>(i));
    }
    mFirst.push_back(static_cast<std::uint32_t>(n));
    leaves = neighbourLeaves(mOrigins);
    mTable = std::make_unique<LeafTable>(mOrigins);
  }
  // The table refers to mOrigins: not copied or moved.
  LeafBins(const LeafBins&) = delete;
  LeafBins& operator=(const LeafBins&) = delete;

  /// Calls `visit(particle)` for every particle in the 27 bins around the leaf at `origin`: the
  /// bins in (x, y, z) offset order, each in particle order.
  template <class Visit>
  void forEachNear(const openvdb::Coord& origin, Visit&& visit) const {
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        for (int c = -1; c <= 1; ++c) {
          const std::int64_t u = mTable->find(origin.offsetBy(8 * a, 8 * b, 8 * c));
          if (u < 0) continue;
          for (std::uint32_t k = mFirst[u]; k < mFirst[u + 1]; ++k)
            visit(mBins[k].second);
        }
  }

  std::vector<openvdb::Vec3d> centres;  ///< index-space positions, in the input's order
  std::vector<openvdb::Coord> leaves;   ///< sorted, distinct: the bins' 27-neighbourhoods

 private:
  std::vector<std::pair<openvdb::Coord, std::uint32_t>> mBins;
  std::vector<openvdb::Coord> mOrigins;
  std::vector<std::uint32_t> mFirst;
  std::unique_ptr<LeafTable> mTable;  // refers to mOrigins
};

}  // namespace sluice::surface::detail
