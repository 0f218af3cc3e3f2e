// The cell-list search must give exactly the brute-force neighbour sets.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <random>

#include "common/errors.h"
#include "sim/neighbor_grid.h"

namespace {

using sluice::sim::bruteForceNeighbours;
using sluice::sim::gridNeighbours;
using sluice::sim::NeighborGrid;
using sluice::sim::PeriodicAxes;

std::vector<Eigen::Vector3d> randomPoints(int dim, std::size_t n, double extent, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.3 * extent, 0.7 * extent);
  std::vector<Eigen::Vector3d> points(n);
  for (auto& p : points)
    p = Eigen::Vector3d(u(rng), u(rng), dim == 3 ? u(rng) : 0.0);
  return points;
}

std::size_t totalPairs(const std::vector<std::vector<std::uint32_t>>& lists) {
  std::size_t n = 0;
  for (const auto& l : lists)
    n += l.size();
  return n;
}

TEST(NeighborGrid, MatchesBruteForceOnRandomParticles) {
  for (int dim : {2, 3}) {
    for (double radius : {0.05, 0.11, 0.26}) {
      const auto points = randomPoints(dim, dim == 2 ? 1500 : 2500, 1.0, 7u + dim);
      const auto expected = bruteForceNeighbours(points, radius, dim);
      const auto got = gridNeighbours(points, radius, dim);
      ASSERT_EQ(got, expected) << "dim " << dim << ", radius " << radius;
      EXPECT_GT(totalPairs(expected), points.size()) << "the test must contain neighbours";
    }
  }
}

TEST(NeighborGrid, ParticlesOnCellBordersAndAtTheRadius) {
  // A lattice of spacing radius/2 starting at the bounding-box corner: points fall exactly on
  // cell faces, on the box's upper faces, and pairs sit exactly at the radius (excluded, as in
  // the brute force) and at half of it (included).
  for (int dim : {2, 3}) {
    const double radius = 0.1;
    std::vector<Eigen::Vector3d> points;
    const int n = dim == 2 ? 21 : 9;
    for (int k = 0; k < (dim == 3 ? n : 1); ++k) {
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i)
          points.emplace_back(i * 0.05, j * 0.05, k * 0.05);
      }
    }
    // Duplicates and points a hair inside the radius of a lattice point.
    points.push_back(points[5]);
    points.emplace_back(0.1 - 1e-12, 0.0, 0.0);
    const auto expected = bruteForceNeighbours(points, radius, dim);
    EXPECT_EQ(gridNeighbours(points, radius, dim), expected) << "dim " << dim;
  }
}

TEST(NeighborGrid, CountingSortIsStableDropsOutsideAndIgnoresThreadCount) {
  const NeighborGrid grid(3, Eigen::Vector3d::Zero(), Eigen::Vector3d::Ones(), 0.1);
  EXPECT_EQ(grid.cellsPerAxis()[0], 12);  // 10 interior cells + 2 padding
  const auto points = randomPoints(3, 50000, 1.0, 3u);
  std::vector<std::uint32_t> keys(points.size());
  std::size_t outside = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    keys[i] = grid.cellOf(points[i].data());
    outside += keys[i] == NeighborGrid::kOutside;
  }
  const double nan = std::nan("");
  const double bad[3] = {nan, 0.5, 0.5};
  EXPECT_EQ(grid.cellOf(bad), NeighborGrid::kOutside);
  ASSERT_GT(outside, 0u);

  std::vector<std::uint32_t> order1, start1, order2, start2;
  tbb::task_arena(1).execute([&] { grid.countingSort(keys, order1, start1); });
  tbb::task_arena(2).execute([&] { grid.countingSort(keys, order2, start2); });
  EXPECT_EQ(order1, order2);
  EXPECT_EQ(start1, start2);
  ASSERT_EQ(order1.size(), points.size() - outside);
  ASSERT_EQ(start1.size(), grid.cellCount() + 1);
  for (std::size_t c = 0; c < grid.cellCount(); ++c) {
    for (std::uint32_t k = start1[c]; k < start1[c + 1]; ++k) {
      ASSERT_EQ(keys[order1[k]], c);
      if (k > start1[c]) {
        ASSERT_LT(order1[k - 1], order1[k]) << "stable within a cell";
      }
    }
  }
}

TEST(NeighborGrid, PeriodicMatchesBruteForceWithTheNearestImage) {
  // Random points in [0, 1) x [0, 0.8) (x [0, 0.9)), every combination of periodic axes, radii
  // from many cells down to the 3-cell minimum; a quarter of the points sit within one radius of
  // a seam, so that most lists cross one.
  const sluice::sim::Box domain{{0.0, 0.0, 0.0}, {1.0, 0.8, 0.9}};
  for (int dim : {2, 3}) {
    std::mt19937 rng(11u + dim);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<Eigen::Vector3d> points(dim == 2 ? 1500 : 2500);
    for (std::size_t i = 0; i < points.size(); ++i) {
      for (int d = 0; d < dim; ++d) {
        double t = u(rng);
        if (i % 4 == 0) t = t < 0.5 ? 0.02 * t : 1.0 - 0.02 * t;  // close to a seam
        points[i][d] = domain.min[d] + t * (domain.max[d] - domain.min[d]);
      }
      if (dim == 2) points[i][2] = 0.0;
    }
    points.push_back(Eigen::Vector3d(0.0, 0.0, 0.0));  // exactly on the lower corner
    const int combos = dim == 2 ? 4 : 8;
    for (int mask = 1; mask < combos; ++mask) {
      const PeriodicAxes periodic{(mask & 1) != 0, (mask & 2) != 0, (mask & 4) != 0};
      for (double radius : {0.05, 0.11, 0.26}) {
        const auto expected = bruteForceNeighbours(points, radius, dim, domain, periodic);
        const auto got = gridNeighbours(points, radius, dim, domain, periodic);
        ASSERT_EQ(got, expected) << "dim " << dim << ", axes mask " << mask << ", radius "
                                 << radius;
        // The seam must matter: more pairs than without periodicity.
        EXPECT_GT(totalPairs(expected), totalPairs(bruteForceNeighbours(points, radius, dim)))
            << "dim " << dim << ", axes mask " << mask << ", radius " << radius;
      }
    }
  }
}

TEST(NeighborGrid, PeriodicAxisNeedsThreeCells) {
  const PeriodicAxes x{true, false, false};
  EXPECT_THROW(NeighborGrid(2, Eigen::Vector3d::Zero(), Eigen::Vector3d(0.5, 1.0, 0.0), 0.2, x),
               sluice::InputError);
  const NeighborGrid grid(2, Eigen::Vector3d::Zero(), Eigen::Vector3d(0.7, 1.0, 0.0), 0.2, x);
  EXPECT_EQ(grid.cellsPerAxis()[0], 3);  // cells of 0.7/3 >= 0.2, no padding
  EXPECT_EQ(grid.cellsPerAxis()[1], 7);  // 5 + 2 padding
  // x = upper is x = lower, the seam: inside (in the first or the last cell, both beside it).
  const double upper[2] = {0.7, 0.5};
  const std::uint32_t seam = grid.cellOf(upper);
  ASSERT_NE(seam, NeighborGrid::kOutside);
  EXPECT_TRUE(grid.cellCoords(seam)[0] == 0 || grid.cellCoords(seam)[0] == 2);
}

}  // namespace
