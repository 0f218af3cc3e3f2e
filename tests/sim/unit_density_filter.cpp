// Density filters (sim/density_filter.h): Shepard reproduces a constant density exactly and MLS
// (Colagrossi & Landrini 2003) a linear one, on a disordered patch with a free edge, in 2D and
// 3D; both through the solver every N steps damp the density noise of a random flow.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "noisy_patch.h"
#include "sim/density_filter.h"
#include "sim/kernels.h"
#include "sim/neighbor_grid.h"
#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::SimParams;
using sluice::sim::Simulation;

struct Patch {
  std::vector<Eigen::Vector3d> x;
  std::vector<std::vector<std::uint32_t>> neighbours;
  double dp = 0.01, h = 0.013;
};

/// A lattice of n^dim points, each jittered by up to 0.3 dp per axis (disordered), so no
/// lattice symmetry can hide an error.
Patch disordered(int dim, int n) {
  Patch p;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (int k = 0; k < (dim == 3 ? n : 1); ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        p.x.emplace_back((i + u(rng)) * p.dp, (j + u(rng)) * p.dp,
                         dim == 3 ? (k + u(rng)) * p.dp : 0.0);
  p.neighbours = sluice::sim::bruteForceNeighbours(p.x, 2.0 * p.h, dim);
  return p;
}

template <int Dim, class Field>
void checkFilter(bool mls, Field field, double tolerance) {
  const Patch p = disordered(Dim, Dim == 2 ? 20 : 9);
  const sluice::sim::CubicSplineKernel<Dim> w(p.h);
  const double mass = 1000.0 * std::pow(p.dp, Dim);
  double worst = 0.0;
  for (std::size_t a = 0; a < p.x.size(); ++a) {
    auto forEach = [&](auto&& visit) {
      for (std::uint32_t b : p.neighbours[a]) {
        const Eigen::Matrix<double, Dim, 1> xab = (p.x[a] - p.x[b]).head<Dim>();
        visit(xab, w.value(xab.norm()), mass, field(p.x[b]));
      }
    };
    const double rho = field(p.x[a]);
    const double filtered =
        mls ? sluice::sim::mlsDensity<Dim>(w.value(0.0), mass, rho, forEach)
            : sluice::sim::shepardDensity<Dim>(w.value(0.0), mass, rho, forEach);
    worst = std::max(worst, std::abs(filtered - rho) / rho);
  }
  std::printf("%dD %s: worst relative error %.3g\n", Dim, mls ? "mls" : "shepard", worst);
  EXPECT_LT(worst, tolerance);
}

double constant(const Eigen::Vector3d&) {
  return 1003.0;
}
// About 2 % across the patch: far larger than any rounding.
double linear(const Eigen::Vector3d& x) {
  return 1000.0 + 60.0 * x.x() - 45.0 * x.y() + 30.0 * x.z();
}

// Double arithmetic: 1e-12 is rounding. Edges and corners included.
TEST(DensityFilter, ShepardKeepsAConstantExactly) {
  checkFilter<2>(false, constant, 1e-12);
  checkFilter<3>(false, constant, 1e-12);
}

TEST(DensityFilter, MlsKeepsALinearFieldExactly) {
  checkFilter<2>(true, linear, 1e-10);
  checkFilter<3>(true, linear, 1e-10);
}

// The test above can fail: Shepard (zeroth order) does not keep the linear field; at the free
// edges it is off by a fraction of the gradient times h.
TEST(DensityFilter, ShepardIsOnlyZerothOrder) {
  const Patch p = disordered(2, 20);
  const sluice::sim::CubicSplineKernel<2> w(p.h);
  double worst = 0.0;
  for (std::size_t a = 0; a < p.x.size(); ++a) {
    auto forEach = [&](auto&& visit) {
      for (std::uint32_t b : p.neighbours[a]) {
        const Eigen::Vector2d xab = (p.x[a] - p.x[b]).head<2>();
        visit(xab, w.value(xab.norm()), 0.1, linear(p.x[b]));
      }
    };
    const double rho = linear(p.x[a]);
    worst = std::max(
        worst,
        std::abs(sluice::sim::shepardDensity<2>(w.value(0.0), 0.1, rho, forEach) - rho) / rho);
  }
  EXPECT_GT(worst, 1e-5);
}

double interiorDensityStd(sluice::sim::DensityFilter filter) {
  SimParams p = sluice::test::noisyPatchParams();
  p.densityFilter = filter;
  p.densityFilterEvery = 10;
  const auto sim = sluice::test::noisyPatch(p);
  // 61 steps: the filter ran at steps 10, ..., 60, the last one just before the final step.
  for (int i = 0; i < 61; ++i)
    sim->step();
  EXPECT_GT(sim->stats().stageSeconds.count("density"), 0u);
  return sluice::test::interiorDensityStd(sim->frame(), p.spacing);
}

TEST(DensityFilter, SolverFiltersDampDensityNoise) {
  using sluice::sim::DensityFilter;
  const double none = interiorDensityStd(DensityFilter::None);
  const double shepard = interiorDensityStd(DensityFilter::Shepard);
  const double mls = interiorDensityStd(DensityFilter::Mls);
  std::printf("interior density std: none %.4f, shepard %.4f, mls %.4f kg/m^3\n", none, shepard,
              mls);
  EXPECT_GT(none, 0.5) << "the random field must build density noise";
  // A filter pass one step before the end removes most of the particle-scale noise; 0.7 leaves
  // room for the noise the last step rebuilds.
  EXPECT_LT(shepard, 0.7 * none);
  EXPECT_LT(mls, 0.7 * none);
}

TEST(DensityFilter, EveryIsValidated) {
  SimParams p;
  p.container = Box{{0, 0, 0}, {1, 1, 1}};
  p.fluid.push_back({Box{{0, 0, 0}, {0.5, 0.5, 0.5}}, Eigen::Vector3d::Zero()});
  p.densityFilter = sluice::sim::DensityFilter::Mls;
  p.densityFilterEvery = 0;
  const auto errors = p.validate();
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].find("/solver/density_filter/every"), std::string::npos);
}

}  // namespace
