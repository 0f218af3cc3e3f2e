// Delta-SPH density diffusion (Molteni & Colagrossi 2009): on a patch with a random velocity
// field (no gravity, no walls within reach), the continuity equation builds density noise; the
// diffusion term must damp it, must leave momentum alone (it only changes densities), and must
// be off by default.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "noisy_patch.h"
#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::SimParams;
using sluice::sim::Simulation;

struct Noise {
  double densityStd = 0;
  Eigen::Vector2d momentum = Eigen::Vector2d::Zero();
};

Noise run(double delta) {
  SimParams p = sluice::test::noisyPatchParams();
  p.densityDiffusion = delta;
  const auto sim = sluice::test::noisyPatch(p);
  for (int i = 0; i < 60; ++i)
    sim->step();
  const auto f = sim->frame();
  Noise out;
  for (std::size_t i = 0; i < f.positions.size(); ++i)
    out.momentum += f.particleMass * f.velocities[i].head<2>().cast<double>();
  out.densityStd = sluice::test::interiorDensityStd(f, p.spacing);
  return out;
}

TEST(DensityDiffusion, DampsDensityNoise) {
  const Noise off = run(0.0), on = run(0.1);
  std::printf("interior density std: delta 0 -> %.4f, delta 0.1 -> %.4f kg/m^3\n", off.densityStd,
              on.densityStd);
  EXPECT_GT(off.densityStd, 0.5) << "the random field must build density noise";
  // delta = 0.1 (the usual value) over 60 steps: a clear reduction, not a rounding effect.
  EXPECT_LT(on.densityStd, 0.8 * off.densityStd);
  // Momentum is untouched by a density-only term (both runs start from the same velocities).
  EXPECT_LT((on.momentum - off.momentum).norm(), 1e-3);
}

TEST(DensityDiffusion, OffByDefaultAndValidated) {
  SimParams p;
  EXPECT_EQ(p.densityDiffusion, 0.0);
  p.container = Box{{0, 0, 0}, {1, 1, 1}};
  p.fluid.push_back({Box{{0, 0, 0}, {0.5, 0.5, 0.5}}, Eigen::Vector3d::Zero()});
  p.densityDiffusion = -0.1;
  const auto errors = p.validate();
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].find("/solver/density_diffusion/delta"), std::string::npos);
}

}  // namespace

// Fourtakas et al. (2019): the diffusion acts on the dynamic density only, so a column at its
// hydrostatic state is left alone, while the Molteni & Colagrossi term diffuses the hydrostatic
// gradient where the kernel support is cut (the free surface, the walls) and drives a spurious
// density drift there.
namespace {

double hydrostaticDrift(double delta, sluice::sim::DensityDiffusion form) {
  SimParams p;
  // The step the drifts were measured with (symplectic, CFL 0.2, the defaults until session 4):
  // the diffusion term is under test, and 10 steps of the Beeman defaults at CFL 0.4 cover twice
  // the time, so the settling drift without diffusion doubles (0.049 kg/m^3) and hides the
  // Molteni drift the test must see (docs/validation.md).
  p.integrator = sluice::sim::Integrator::Symplectic;
  p.cfl = 0.2;
  p.dimension = 2;
  p.spacing = 0.01;
  p.densityDiffusion = delta;
  p.densityDiffusionForm = form;
  p.container = Box{{0, 0, 0}, {0.3, 0.4, 0}};
  p.fluid.push_back({Box{{0, 0, 0}, {0.3, 0.3, 0}}, Eigen::Vector3d::Zero()});
  const auto sim = Simulation::create(p);
  const auto f0 = sim->frame();
  for (int i = 0; i < 10; ++i)
    sim->step();
  const auto f1 = sim->frame();
  double drift = 0.0;
  for (std::size_t i = 0; i < f0.densities.size(); ++i)
    drift = std::max(drift, static_cast<double>(std::abs(f1.densities[i] - f0.densities[i])));
  return drift;
}

}  // namespace

TEST(DensityDiffusion, FourtakasLeavesTheHydrostaticStateAlone) {
  using sluice::sim::DensityDiffusion;
  const double none = hydrostaticDrift(0.0, DensityDiffusion::MolteniColagrossi);
  const double molteni = hydrostaticDrift(0.1, DensityDiffusion::MolteniColagrossi);
  const double fourtakas = hydrostaticDrift(0.1, DensityDiffusion::Fourtakas);
  std::printf("max density drift over 10 steps: none %.4f, molteni %.4f, fourtakas %.4f kg/m^3\n",
              none, molteni, fourtakas);
  // The drift without diffusion is the wall and surface settling itself; Fourtakas must add
  // (nearly) nothing to it, Molteni clearly more.
  EXPECT_GT(molteni, 1.5 * none);
  EXPECT_LT(fourtakas, 1.2 * none + 1e-3);
}
