// Kernel gradient correction (Bonet & Lok 1999, sim/kernel_correction.h): on a disordered patch
// the corrected SPH gradient of a linear field is exact (to rounding) wherever the correction
// applies, while the uncorrected one is off by percents; in the solver the symmetrised pair
// form keeps linear momentum (unit_momentum covers the rest).
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "sim/kernel_correction.h"
#include "sim/kernels.h"
#include "sim/neighbor_grid.h"
#include "sim/simulation.h"

namespace {

template <int Dim>
struct Result {
  double corrected = 0, uncorrected = 0;
  int interior = 0, fallbacks = 0;
};

template <int Dim>
Result<Dim> gradientErrors() {
  using Vec = Eigen::Matrix<double, Dim, 1>;
  using Mat = Eigen::Matrix<double, Dim, Dim>;
  const int n = Dim == 2 ? 20 : 9;
  const double dp = 0.01, h = 1.3 * dp;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  std::vector<Eigen::Vector3d> x;
  for (int k = 0; k < (Dim == 3 ? n : 1); ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        x.emplace_back((i + u(rng)) * dp, (j + u(rng)) * dp, Dim == 3 ? (k + u(rng)) * dp : 0.0);
  const auto nb = sluice::sim::bruteForceNeighbours(x, 2.0 * h, Dim);
  const sluice::sim::WendlandC2Kernel<Dim> w(h);
  const double volume = std::pow(dp, Dim);
  Vec gradPhi;
  for (int d = 0; d < Dim; ++d)
    gradPhi[d] = 1.0 + 0.7 * d;  // phi = 2 + gradPhi . x
  auto phi = [&](const Eigen::Vector3d& p) { return 2.0 + gradPhi.dot(p.head<Dim>()); };
  Result<Dim> r;
  for (std::size_t a = 0; a < x.size(); ++a) {
    auto forEach = [&](auto&& visit) {
      for (std::uint32_t b : nb[a]) {
        const Vec xab = (x[a] - x[b]).head<Dim>();
        visit(xab, Vec(w.gradientFactor(xab.norm()) * xab), volume);
      }
    };
    const Mat l = sluice::sim::kernelCorrectionMatrix<Dim>(forEach);
    if (l == Mat::Identity()) {
      ++r.fallbacks;  // a free edge: the correction is off there by design
      continue;
    }
    Vec raw = Vec::Zero();
    for (std::uint32_t b : nb[a]) {
      const Vec xab = (x[a] - x[b]).head<Dim>();
      raw += volume * (phi(x[b]) - phi(x[a])) * w.gradientFactor(xab.norm()) * xab;
    }
    r.corrected = std::max(r.corrected, (l * raw - gradPhi).norm() / gradPhi.norm());
    r.uncorrected = std::max(r.uncorrected, (raw - gradPhi).norm() / gradPhi.norm());
    ++r.interior;
  }
  return r;
}

template <int Dim>
void check() {
  const auto r = gradientErrors<Dim>();
  std::printf("%dD: %d corrected, %d at edges; max relative error corrected %.3g, raw %.3g\n", Dim,
              r.interior, r.fallbacks, r.corrected, r.uncorrected);
  ASSERT_GT(r.interior, Dim == 2 ? 200 : 150) << "the correction must apply inside the patch";
  // Double arithmetic: exact up to rounding (1e-10); the raw gradient misses by percents, so the
  // check would fail without the correction.
  EXPECT_LT(r.corrected, 1e-10);
  EXPECT_GT(r.uncorrected, 1e-2);
}

TEST(KernelCorrection, LinearGradientExactOnDisorderedPatch2D) {
  check<2>();
}
TEST(KernelCorrection, LinearGradientExactOnDisorderedPatch3D) {
  check<3>();
}

TEST(KernelCorrection, IdentityWhenTheSupportIsNearlyEmpty) {
  // One neighbour: M is rank one, so the correction must fall back rather than blow up.
  auto one = [](auto&& visit) {
    visit(Eigen::Vector2d(0.01, 0.0), Eigen::Vector2d(-50.0, 0.0), 1e-4);
  };
  EXPECT_EQ(sluice::sim::kernelCorrectionMatrix<2>(one), Eigen::Matrix2d::Identity());
}

// Through the solver: a dam break with the correction runs, keeps its particles, and stays
// close to the uncorrected run (the correction changes the gradients by percents, not more).
TEST(KernelCorrection, SolverRunsADamBreak) {
  sluice::sim::SimParams p;
  p.dimension = 2;
  p.spacing = 0.02;
  p.kernel = sluice::sim::KernelType::Wendland;
  p.container = sluice::sim::Box{{0, 0, 0}, {1.0, 0.6, 0}};
  p.fluid.push_back({sluice::sim::Box{{0, 0, 0}, {0.3, 0.4, 0}}, Eigen::Vector3d::Zero()});
  auto front = [&](bool correction) {
    p.kernelCorrection = correction;
    const auto sim = sluice::sim::Simulation::create(p);
    sim->advanceTo(0.15);
    EXPECT_EQ(sim->stats().removedParticles, 0u);
    float x = 0;
    for (const auto& q : sim->frame().positions)
      x = std::max(x, q.x());
    return x;
  };
  const float plain = front(false), corrected = front(true);
  std::printf("surge front at 0.15 s: plain %.4f m, corrected %.4f m\n", plain, corrected);
  EXPECT_GT(corrected, 0.35f) << "the column must collapse";
  EXPECT_NEAR(corrected, plain, 2.0 * p.spacing);
}

}  // namespace
