// Sluice's own Zhu & Bridson rasteriser against OpenVDB's rasterizeSmoothSpheres (the reference
// it replaces on the default parameters): the same active voxels, the same values to float
// rounding (render/surface/averaged.h).

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "render/surface/averaged.h"

namespace {

using sluice::surface::detail::rasterizeAveragedSpheres;
using sluice::surface::detail::rasterizeAveragedSpheresOpenVdb;

/// Compares the two grids voxel by voxel: every active voxel of one is active in the other
/// (`allowedFlips` voxels excepted) and the values differ by at most `tolerance` (m).
void expectSameField(const openvdb::FloatGrid& mine, const openvdb::FloatGrid& ref,
                     double tolerance) {
  ASSERT_GT(ref.activeVoxelCount(), 1000u);
  EXPECT_EQ(mine.activeVoxelCount(), ref.activeVoxelCount());
  auto mineAcc = mine.getConstAccessor();
  auto refAcc = ref.getConstAccessor();
  std::size_t missing = 0;
  double worst = 0.0;
  for (auto it = ref.cbeginValueOn(); it; ++it) {
    if (!mineAcc.isValueOn(it.getCoord())) {
      ++missing;
      continue;
    }
    worst = std::max(worst, double(std::fabs(*it - mineAcc.getValue(it.getCoord()))));
  }
  for (auto it = mine.cbeginValueOn(); it; ++it)
    if (!refAcc.isValueOn(it.getCoord())) ++missing;
  EXPECT_EQ(missing, 0u);
  EXPECT_LE(worst, tolerance);
  // Inactive values agree in sign (outside background, clamped inside) where both have them.
  std::size_t signs = 0;
  for (auto it = ref.cbeginValueOff(); it; ++it)
    if (it.isVoxelValue() && ((*it < 0) != (mineAcc.getValue(it.getCoord()) < 0))) ++signs;
  EXPECT_EQ(signs, 0u);
}

/// An nx x ny x nz cubic lattice of spacing dp, each particle moved by up to +-amplitude dp along
/// each axis.
std::vector<Eigen::Vector3f> jitteredBlock(int nx, int ny, int nz, double dp, float amplitude,
                                           std::mt19937& rng) {
  std::uniform_real_distribution<float> jitter(-amplitude * dp, amplitude * dp);
  std::vector<Eigen::Vector3f> pos;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k)
        pos.emplace_back((i + 0.5) * dp + jitter(rng), (j + 0.5) * dp + jitter(rng),
                         (k + 0.5) * dp + jitter(rng));
  return pos;
}

TEST(AveragedRaster, MatchesOpenVdbOnAJitteredBlockAndASpray) {
  openvdb::initialize();
  const double dp = 0.01;
  std::mt19937 rng(7);
  std::vector<Eigen::Vector3f> pos = jitteredBlock(18, 12, 15, dp, 0.15f, rng);
  // A loose spray above it: pairs, clumps and lone drops.
  std::uniform_real_distribution<float> spread(0.0f, 0.18f);
  for (int i = 0; i < 300; ++i)
    pos.emplace_back(spread(rng), 0.14f + spread(rng) * 0.5f, spread(rng) * 0.8f);
  const auto xf = openvdb::math::Transform::createLinearTransform(0.5 * dp);
  const auto mine = rasterizeAveragedSpheres(pos, dp, 2.0 * dp, 3.0, xf);
  const auto ref = rasterizeAveragedSpheresOpenVdb(pos, dp, 2.0 * dp, 3.0, xf);
  // float sums against OpenVDB's double ones: 1e-6 m is 2e-4 voxel.
  expectSameField(*mine, *ref, 1e-6);
}

TEST(AveragedRaster, MatchesOpenVdbAtAFinerVoxelAndAWiderSupport) {
  openvdb::initialize();
  const double dp = 0.01;
  std::mt19937 rng(11);
  const std::vector<Eigen::Vector3f> pos = jitteredBlock(10, 10, 10, dp, 0.1f, rng);
  // voxel dp / 3, support 2.3 dp: 6.9 voxels, the widest the own rasteriser takes.
  const auto xf = openvdb::math::Transform::createLinearTransform(dp / 3.0);
  const auto mine = rasterizeAveragedSpheres(pos, 1.1 * dp, 2.3 * dp, 3.0, xf);
  const auto ref = rasterizeAveragedSpheresOpenVdb(pos, 1.1 * dp, 2.3 * dp, 3.0, xf);
  expectSameField(*mine, *ref, 1e-6);
}

}  // namespace
