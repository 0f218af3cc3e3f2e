#include "sim/neighbor_grid.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "common/errors.h"

namespace sluice::sim {

NeighborGrid::NeighborGrid(int dimension, const Eigen::Vector3d& lower,
                           const Eigen::Vector3d& upper, double cellSize,
                           const PeriodicAxes& periodic)
    : mDimension(dimension), mCellSize(cellSize), mLower(lower), mUpper(upper) {
  for (int d = 0; d < 3; ++d) {
    if (d < dimension && periodic[d]) {
      // Whole cells of at least cellSize tile the period exactly.
      const double length = upper[d] - lower[d];
      const int cells = static_cast<int>(std::floor(length / cellSize * (1.0 + 1e-12)));
      if (cells < 3) {
        throw InputError("periodic axis " + std::to_string(d) + ": a period of " +
                         std::to_string(length) + " m holds " + std::to_string(cells) +
                         " neighbour cells of " + std::to_string(cellSize) +
                         " m; at least 3 are needed");
      }
      mPeriodic[d] = true;
      mCells[d] = cells;
      mInvCell[d] = cells / length;
    } else if (d < dimension) {
      mInvCell[d] = 1.0 / cellSize;
      const int interior =
          std::max(1, static_cast<int>(std::ceil((upper[d] - lower[d]) * mInvCell[d])));
      mCells[d] = interior + 2;
    } else {
      mCells[d] = 1;
    }
  }
  if (dimension == 2) {
    mLower[2] = 0.0;
    mUpper[2] = 0.0;
  }
}

void NeighborGrid::countingSort(const std::vector<std::uint32_t>& keys,
                                std::vector<std::uint32_t>& order,
                                std::vector<std::uint32_t>& cellStart, std::uint32_t base) const {
  const std::size_t n = keys.size();
  const std::size_t cells = cellCount();
  // A few chunks per thread; each chunk counts its own histogram, so no atomics and the
  // (cell, chunk, index) order of the scatter keeps the sort stable.
  constexpr std::size_t kMinChunk = 8192;
  const std::size_t threads = static_cast<std::size_t>(tbb::this_task_arena::max_concurrency());
  const std::size_t chunks = std::clamp<std::size_t>(n / kMinChunk, 1, 2 * threads);
  const std::size_t chunkSize = (n + chunks - 1) / chunks;
  // Every pass over the cells is parallel too: the grid spans the whole domain (four container
  // heights of mostly empty air), so in 2D it has several cells per particle and a serial scan
  // of it was the part of the step that did not scale.
  constexpr std::size_t kCellBlock = 4096;
  const std::size_t cellBlocks = (cells + kCellBlock - 1) / kCellBlock;
  auto overCellBlocks = [&](auto&& body) {
    tbb::parallel_for(std::size_t(0), cellBlocks, [&](std::size_t b) {
      body(b, b * kCellBlock, std::min(cells, (b + 1) * kCellBlock));
    });
  };

  mChunkCounts.resize(chunks * cells);
  overCellBlocks([&](std::size_t, std::size_t begin, std::size_t end) {
    for (std::size_t t = 0; t < chunks; ++t) {
      std::fill(mChunkCounts.begin() + static_cast<std::ptrdiff_t>(t * cells + begin),
                mChunkCounts.begin() + static_cast<std::ptrdiff_t>(t * cells + end), 0u);
    }
  });
  auto chunkBody = [&](auto&& perKey) {
    tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t t) {
      const std::size_t begin = t * chunkSize;
      const std::size_t end = std::min(n, begin + chunkSize);
      std::uint32_t* counts = mChunkCounts.data() + t * cells;
      for (std::size_t i = begin; i < end; ++i) {
        if (keys[i] != kOutside) perKey(counts, i);
      }
    });
  };
  chunkBody([&](std::uint32_t* counts, std::size_t i) { ++counts[keys[i]]; });

  // Parallel exclusive scan in (cell, chunk) order: block totals, a short serial scan over the
  // blocks, then each block writes its offsets.
  mBlockOffsets.resize(cellBlocks + 1);
  overCellBlocks([&](std::size_t b, std::size_t begin, std::size_t end) {
    std::uint32_t total = 0;
    for (std::size_t t = 0; t < chunks; ++t) {
      const std::uint32_t* counts = mChunkCounts.data() + t * cells;
      for (std::size_t c = begin; c < end; ++c)
        total += counts[c];
    }
    mBlockOffsets[b + 1] = total;
  });
  mBlockOffsets[0] = 0;
  for (std::size_t b = 0; b < cellBlocks; ++b)
    mBlockOffsets[b + 1] += mBlockOffsets[b];
  cellStart.resize(cells + 1);
  overCellBlocks([&](std::size_t b, std::size_t begin, std::size_t end) {
    std::uint32_t running = mBlockOffsets[b];
    for (std::size_t c = begin; c < end; ++c) {
      cellStart[c] = base + running;
      for (std::size_t t = 0; t < chunks; ++t) {
        const std::uint32_t count = mChunkCounts[t * cells + c];
        mChunkCounts[t * cells + c] = running;  // becomes the chunk's write cursor
        running += count;
      }
    }
  });
  const std::uint32_t total = mBlockOffsets[cellBlocks];
  cellStart[cells] = base + total;
  order.resize(total);
  chunkBody([&](std::uint32_t* cursor, std::size_t i) {
    order[cursor[keys[i]]++] = static_cast<std::uint32_t>(i);
  });
}

std::vector<std::vector<std::uint32_t>> bruteForceNeighbours(
    const std::vector<Eigen::Vector3d>& points, double radius, int dimension) {
  std::vector<std::vector<std::uint32_t>> result(points.size());
  const double r2 = radius * radius;
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (std::size_t j = 0; j < points.size(); ++j) {
      if (i == j) continue;
      if ((points[i] - points[j]).head(dimension).squaredNorm() < r2) {
        result[i].push_back(static_cast<std::uint32_t>(j));
      }
    }
  }
  return result;
}

namespace {

/// Neighbour lists through a grid, comparing each row piece against the centre moved by the
/// row's image offset.
std::vector<std::vector<std::uint32_t>> searchGrid(const NeighborGrid& grid,
                                                   const std::vector<Eigen::Vector3d>& points,
                                                   double radius, int dimension) {
  std::vector<std::vector<std::uint32_t>> result(points.size());
  std::vector<std::uint32_t> keys(points.size()), order, cellStart;
  for (std::size_t i = 0; i < points.size(); ++i)
    keys[i] = grid.cellOf(points[i].data());
  grid.countingSort(keys, order, cellStart);
  const double r2 = radius * radius;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, points.size()), [&](const auto& range) {
    for (std::size_t i = range.begin(); i < range.end(); ++i) {
      auto& list = result[i];
      if (keys[i] == NeighborGrid::kOutside) continue;
      grid.forEachNeighbourRowImage(
          keys[i], [&](std::uint32_t first, std::uint32_t end, const std::array<int, 3>& image) {
            double centre[3];
            for (int d = 0; d < 3; ++d)
              centre[d] = points[i][d] - (d < dimension ? image[d] * grid.period(d) : 0.0);
            for (std::uint32_t k = cellStart[first]; k < cellStart[end]; ++k) {
              const std::uint32_t j = order[k];
              double s = 0.0;
              for (int d = 0; d < dimension; ++d) {
                const double dx = centre[d] - points[j][d];
                s += dx * dx;
              }
              if (j != i && s < r2) list.push_back(j);
            }
          });
      std::sort(list.begin(), list.end());
    }
  });
  return result;
}

}  // namespace

std::vector<std::vector<std::uint32_t>> gridNeighbours(const std::vector<Eigen::Vector3d>& points,
                                                       double radius, int dimension) {
  if (points.empty()) return {};
  Eigen::Vector3d lower = points[0], upper = points[0];
  for (const auto& p : points) {
    lower = lower.cwiseMin(p);
    upper = upper.cwiseMax(p);
  }
  return searchGrid(NeighborGrid(dimension, lower, upper, radius), points, radius, dimension);
}

std::vector<std::vector<std::uint32_t>> bruteForceNeighbours(
    const std::vector<Eigen::Vector3d>& points, double radius, int dimension, const Box& domain,
    const PeriodicAxes& periodic) {
  std::vector<std::vector<std::uint32_t>> result(points.size());
  const double r2 = radius * radius;
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (std::size_t j = 0; j < points.size(); ++j) {
      if (i == j) continue;
      double s = 0.0;
      for (int d = 0; d < dimension; ++d) {
        double dx = points[i][d] - points[j][d];
        if (periodic[d]) {
          const double length = domain.max[d] - domain.min[d];
          dx -= length * std::round(dx / length);  // the nearest image
        }
        s += dx * dx;
      }
      if (s < r2) result[i].push_back(static_cast<std::uint32_t>(j));
    }
  }
  return result;
}

std::vector<std::vector<std::uint32_t>> gridNeighbours(const std::vector<Eigen::Vector3d>& points,
                                                       double radius, int dimension,
                                                       const Box& domain,
                                                       const PeriodicAxes& periodic) {
  return searchGrid(NeighborGrid(dimension, domain.min, domain.max, radius, periodic), points,
                    radius, dimension);
}

}  // namespace sluice::sim
