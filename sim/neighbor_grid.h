#pragma once
/// @file
/// Flat cell-list neighbour search (after CompactNSearch and DualSPHysics): cubic cells of the
/// support radius over a fixed box, particles sorted by cell with a stable counting sort into
/// cell start offsets, rebuilt every step. With cells of the support radius, the neighbours of a
/// particle lie in the 3^Dim cells around its own; x is the fastest-varying cell axis, so each
/// row of three cells along x is one contiguous run of sorted particles (3 runs in 2D, 9 in 3D).
///
/// Periodic axes (Taylor-Green, Poiseuille): the grid spans exactly one period [lower, upper)
/// with no padding cells, and a neighbour row that runs off one end continues at the other.
/// Each row piece carries the image offset (-1, 0 or +1 periods per axis) of the particles in it,
/// so callers compare against the minimum image without a per-pair wrap. A periodic axis needs at
/// least 3 cells, so that the 3 rows around a cell are distinct and the nearest image is unique.
///
/// A brute-force search is kept compiled beside it as the reference the tests compare against.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <vector>

#include "sim/frame.h"

namespace sluice::sim {

/// Which axes wrap around (x, y, z). Only the first `dimension` entries count.
using PeriodicAxes = std::array<bool, 3>;

class NeighborGrid {
 public:
  /// Key of a position outside the grid box: such particles are dropped by countingSort().
  static constexpr std::uint32_t kOutside = std::numeric_limits<std::uint32_t>::max();

  NeighborGrid() = default;
  /// A grid over [lower, upper] (m) with cells of `cellSize` (m), plus one padding cell on each
  /// side so that every particle inside the box has all its neighbour cells. In 2D the z axis has
  /// one cell and z is ignored. A periodic axis has no padding: [lower, upper) is one period,
  /// divided into floor(period / cellSize) cells (at least 3, else InputError) of at least
  /// `cellSize`.
  NeighborGrid(int dimension, const Eigen::Vector3d& lower, const Eigen::Vector3d& upper,
               double cellSize, const PeriodicAxes& periodic = {false, false, false});

  int dimension() const { return mDimension; }
  double cellSize() const { return mCellSize; }
  const std::array<int, 3>& cellsPerAxis() const { return mCells; }
  std::size_t cellCount() const {
    return static_cast<std::size_t>(mCells[0]) * mCells[1] * mCells[2];
  }
  const Eigen::Vector3d& lower() const { return mLower; }
  const Eigen::Vector3d& upper() const { return mUpper; }
  const PeriodicAxes& periodic() const { return mPeriodic; }
  bool anyPeriodic() const { return mPeriodic[0] || mPeriodic[1] || mPeriodic[2]; }
  /// Length of the period along `axis` (upper - lower), m; meaningful for periodic axes.
  double period(int axis) const { return mUpper[axis] - mLower[axis]; }

  /// Cell of a position (x, y[, z]), or kOutside when it is outside [lower, upper] or not finite.
  template <class T>
  std::uint32_t cellOf(const T* x) const {
    int c[3] = {0, 0, 0};
    for (int d = 0; d < mDimension; ++d) {
      const double v = static_cast<double>(x[d]);
      // Written so that NaN fails the test too.
      if (!(v >= mLower[d] && v <= mUpper[d])) return kOutside;
      if (mPeriodic[d]) {
        // x = upper is the same point as x = lower.
        c[d] = static_cast<int>((v - mLower[d]) * mInvCell[d]);
        if (c[d] >= mCells[d]) c[d] = 0;
      } else {
        c[d] = 1 + static_cast<int>((v - mLower[d]) * mInvCell[d]);
        if (c[d] > mCells[d] - 2) c[d] = mCells[d] - 2;
      }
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
  /// [firstCell, endCell) are x-adjacent cells, contiguous in sorted order (the three around
  /// `cell`, or two pieces of them where a periodic x axis wraps). `cell` must not be a padding
  /// cell (cellOf() never returns one).
  template <class F>
  void forEachNeighbourRow(std::uint32_t cell, F&& f) const {
    forEachNeighbourRowImage(cell, [&](std::uint32_t first, std::uint32_t end,
                                       const std::array<int, 3>&) { f(first, end); });
  }

  /// Like forEachNeighbourRow(), and also passes the image offset of the row piece: a particle
  /// at x in those cells is near `cell` as its image x + image[d] * period(d) (image is 0 on
  /// non-periodic axes and for rows that do not cross a seam).
  template <class F>
  void forEachNeighbourRowImage(std::uint32_t cell, F&& f) const {
    const auto c = cellCoords(cell);
    const int zLo = mDimension == 3 ? c[2] - 1 : 0;
    const int zHi = mDimension == 3 ? c[2] + 1 : 0;
    std::array<int, 3> image{0, 0, 0};
    for (int z0 = zLo; z0 <= zHi; ++z0) {
      const int z = wrap(2, z0, image[2]);
      for (int y0 = c[1] - 1; y0 <= c[1] + 1; ++y0) {
        const int y = wrap(1, y0, image[1]);
        if (!mPeriodic[0] || (c[0] > 0 && c[0] < mCells[0] - 1)) {
          image[0] = 0;
          const std::uint32_t first = cellIndex(c[0] - 1, y, z);
          f(first, first + 3, image);
        } else if (c[0] == 0) {
          // Row n-1, 0, 1: the last cell is the left neighbour across the seam.
          image[0] = -1;
          f(cellIndex(mCells[0] - 1, y, z), cellIndex(mCells[0], y, z), image);
          image[0] = 0;
          f(cellIndex(0, y, z), cellIndex(2, y, z), image);
        } else {
          // Row n-2, n-1, 0: the first cell is the right neighbour across the seam.
          image[0] = 0;
          f(cellIndex(mCells[0] - 2, y, z), cellIndex(mCells[0], y, z), image);
          image[0] = 1;
          f(cellIndex(0, y, z), cellIndex(1, y, z), image);
        }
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
  /// A neighbour cell coordinate along `axis`, wrapped on a periodic axis; sets the image.
  int wrap(int axis, int coord, int& image) const {
    image = 0;
    if (!mPeriodic[axis]) return coord;
    if (coord < 0) {
      image = -1;
      return coord + mCells[axis];
    }
    if (coord >= mCells[axis]) {
      image = 1;
      return coord - mCells[axis];
    }
    return coord;
  }

  int mDimension = 3;
  double mCellSize = 1.0;
  Eigen::Vector3d mInvCell = Eigen::Vector3d::Ones();  ///< 1 / cell size per axis
  Eigen::Vector3d mLower = Eigen::Vector3d::Zero();
  Eigen::Vector3d mUpper = Eigen::Vector3d::Zero();
  std::array<int, 3> mCells{1, 1, 1};
  PeriodicAxes mPeriodic{false, false, false};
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

/// Brute-force reference with periodic axes: distances are taken to the nearest image, the
/// periodic axes wrapping over [domain.min, domain.max). Points must lie in the domain.
std::vector<std::vector<std::uint32_t>> bruteForceNeighbours(
    const std::vector<Eigen::Vector3d>& points, double radius, int dimension, const Box& domain,
    const PeriodicAxes& periodic);

/// The periodic answer through NeighborGrid over `domain` (image offsets of the rows, no per-pair
/// wrap). Each periodic extent must hold at least 3 cells of `radius`.
std::vector<std::vector<std::uint32_t>> gridNeighbours(const std::vector<Eigen::Vector3d>& points,
                                                       double radius, int dimension,
                                                       const Box& domain,
                                                       const PeriodicAxes& periodic);

}  // namespace sluice::sim
