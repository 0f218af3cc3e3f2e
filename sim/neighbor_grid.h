#pragma once
/// @file
/// Flat cell-list neighbour search (after CompactNSearch and DualSPHysics): cubic cells of the
/// support radius over a fixed box, particles sorted by cell with a stable counting sort into
/// cell start offsets, rebuilt every step. With cells of the support radius, the neighbours of a
/// particle lie in the 3^Dim cells around its own; x is the fastest-varying cell axis, so each
/// row of three cells along x is one contiguous run of sorted particles (3 runs in 2D, 9 in 3D).
///
/// A brute-force search is kept compiled beside it as the reference the tests compare against.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

namespace sluice::sim {

class NeighborGrid {
 public:
  /// Key of a position outside the grid box: such particles are dropped by countingSort().
  static constexpr std::uint32_t kOutside = std::numeric_limits<std::uint32_t>::max();

  NeighborGrid() = default;
  /// A grid over [lower, upper] (m) with cells of `cellSize` (m), plus one padding cell on each
  /// side so that every particle inside the box has all its neighbour cells. In 2D the z axis has
  /// one cell and z is ignored.
  NeighborGrid(int dimension, const Eigen::Vector3d& lower, const Eigen::Vector3d& upper,
               double cellSize);

  int dimension() const { return mDimension; }
  double cellSize() const { return mCellSize; }
  const std::array<int, 3>& cellsPerAxis() const { return mCells; }
  std::size_t cellCount() const {
    return static_cast<std::size_t>(mCells[0]) * mCells[1] * mCells[2];
  }
  const Eigen::Vector3d& lower() const { return mLower; }
  const Eigen::Vector3d& upper() const { return mUpper; }

  /// Cell of a position (x, y[, z]), or kOutside when it is outside [lower, upper] or not finite.
  template <class T>
  std::uint32_t cellOf(const T* x) const {
    int c[3] = {0, 0, 0};
    for (int d = 0; d < mDimension; ++d) {
      const double v = static_cast<double>(x[d]);
      // Written so that NaN fails the test too.
      if (!(v >= mLower[d] && v <= mUpper[d])) return kOutside;
      c[d] = 1 + static_cast<int>((v - mLower[d]) * mInvCellSize);
      if (c[d] > mCells[d] - 2) c[d] = mCells[d] - 2;
    }
    return cellIndex(c[0], c[1], c[2]);
  }

  std::uint32_t cellIndex(int ix, int iy, int iz) const {
    return static_cast<std::uint32_t>(ix + mCells[0] * (iy + mCells[1] * iz));
  }
  std::array<int, 3> cellCoords(std::uint32_t cell) const {
    const int ix = static_cast<int>(cell % static_cast<std::uint32_t>(mCells[0]));
    const std::uint32_t rest = cell / static_cast<std::uint32_t>(mCells[0]);
    return {ix, static_cast<int>(rest % static_cast<std::uint32_t>(mCells[1])),
            static_cast<int>(rest / static_cast<std::uint32_t>(mCells[1]))};
  }

  /// Calls f(firstCell, endCell) for each row of neighbour cells of `cell`: the cells
  /// [firstCell, endCell) are the three x-adjacent cells, contiguous in sorted order. `cell` must
  /// not be a padding cell (cellOf() never returns one).
  template <class F>
  void forEachNeighbourRow(std::uint32_t cell, F&& f) const {
    const auto c = cellCoords(cell);
    const int zLo = mDimension == 3 ? c[2] - 1 : 0;
    const int zHi = mDimension == 3 ? c[2] + 1 : 0;
    for (int z = zLo; z <= zHi; ++z) {
      for (int y = c[1] - 1; y <= c[1] + 1; ++y) {
        const std::uint32_t first = cellIndex(c[0] - 1, y, z);
        f(first, first + 3);
      }
    }
  }

  /// Stable counting sort by cell, parallel over chunks of particles with oneTBB (deterministic:
  /// the result does not depend on the thread count). On return `order` lists the particles
  /// whose key is not kOutside, sorted by cell and by index within a cell, and the particles of
  /// cell c are order[cellStart[c] - base .. cellStart[c+1] - base). cellStart has
  /// cellCount() + 1 entries; `base` is added to each (the solver's fluid starts after the
  /// boundary). Every pass, over particles and over cells, is parallel.
  void countingSort(const std::vector<std::uint32_t>& keys, std::vector<std::uint32_t>& order,
                    std::vector<std::uint32_t>& cellStart, std::uint32_t base = 0) const;

 private:
  int mDimension = 3;
  double mCellSize = 1.0;
  double mInvCellSize = 1.0;
  Eigen::Vector3d mLower = Eigen::Vector3d::Zero();
  Eigen::Vector3d mUpper = Eigen::Vector3d::Zero();
  Eigen::Vector3d mOrigin = Eigen::Vector3d::Zero();
  std::array<int, 3> mCells{1, 1, 1};
  mutable std::vector<std::uint32_t> mChunkCounts;   // scratch of countingSort, reused
  mutable std::vector<std::uint32_t> mBlockOffsets;  // scratch of countingSort, reused
};

/// Reference search, O(n^2): for each point, the ascending indices of the other points closer
/// than `radius` (strictly). Only the first `dimension` coordinates count.
std::vector<std::vector<std::uint32_t>> bruteForceNeighbours(
    const std::vector<Eigen::Vector3d>& points, double radius, int dimension);

/// The same answer computed through NeighborGrid (cells of `radius` over the points' bounding
/// box, counting sort, neighbour rows), in parallel. Lists are ascending.
std::vector<std::vector<std::uint32_t>> gridNeighbours(const std::vector<Eigen::Vector3d>& points,
                                                       double radius, int dimension);

}  // namespace sluice::sim
