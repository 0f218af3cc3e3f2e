// Equations of state: Tait and linear values, their inverses, and that the solver uses the one
// SimParams::eos names (through the hydrostatic initial state, which goes through the inverse).
#include <gtest/gtest.h>

#include <cmath>

#include "sim/eos.h"
#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::Eos;
using sluice::sim::EquationOfState;
using sluice::sim::SimParams;
using sluice::sim::Simulation;

TEST(Eos, TaitValuesAndInverse) {
  const Eos eos(1000.0, 20.0, 7.0, EquationOfState::Tait);
  const double b = 20.0 * 20.0 * 1000.0 / 7.0;
  EXPECT_DOUBLE_EQ(eos.pressure(1000.0), 0.0);
  EXPECT_NEAR(eos.pressure(1010.0), b * (std::pow(1.01, 7.0) - 1.0), 1e-9 * b);
  const Eos eos5(1000.0, 20.0, 5.0);
  EXPECT_NEAR(eos5.pressure(990.0), 400.0 * 1000.0 / 5.0 * (std::pow(0.99, 5.0) - 1.0), 1e-6);
  for (double p : {-1000.0, 0.0, 500.0, 4.0e4}) {
    EXPECT_NEAR(eos.pressure(eos.density(p)), p, 1e-9 * b) << p;
  }
}

TEST(Eos, LinearValuesAndInverse) {
  const Eos eos(1000.0, 20.0, 7.0, EquationOfState::Linear);
  EXPECT_DOUBLE_EQ(eos.pressure(1000.0), 0.0);
  EXPECT_NEAR(eos.pressure(1010.0), 400.0 * 10.0, 1e-9);
  EXPECT_NEAR(eos.pressure(990.0), -400.0 * 10.0, 1e-9);
  // Float evaluation, as in the solver.
  EXPECT_NEAR(eos.pressure(1010.0f), 4000.0f, 1e-2f);
  for (double p : {-1000.0, 0.0, 500.0, 4.0e4}) {
    EXPECT_NEAR(eos.pressure(eos.density(p)), p, 1e-9 * 4.0e5) << p;
  }
  // Same slope as Tait at rest (both have sound speed c0), different curvature.
  const Eos tait(1000.0, 20.0, 7.0);
  EXPECT_NEAR(eos.pressure(1000.01), tait.pressure(1000.01), 1e-3 * 4.0);
  EXPECT_GT(tait.pressure(1050.0), eos.pressure(1050.0) * 1.1);
}

// The hydrostatic initial density comes from the inverse EOS, and frame() reports the pressure
// of the chosen EOS: both must give p = rho0 g depth, and the densities must differ between
// the two equations where the expansion of Tait is visibly nonlinear.
TEST(Eos, SolverUsesTheChosenEquation) {
  SimParams p;
  p.dimension = 2;
  p.spacing = 0.02;
  p.soundSpeed = 5.0;  // low, so that rho - rho0 is large and Tait differs from linear
  p.container = Box{{0, 0, 0}, {0.4, 1.0, 0}};
  p.fluid.push_back({Box{{0, 0, 0}, {0.4, 1.0, 0}}, Eigen::Vector3d::Zero()});
  double maxRho[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    p.eos = k == 0 ? EquationOfState::Tait : EquationOfState::Linear;
    const auto sim = Simulation::create(p);
    const auto f = sim->frame();
    ASSERT_GT(f.positions.size(), 100u);
    for (std::size_t i = 0; i < f.positions.size(); ++i) {
      const double depth = 1.0 - f.positions[i].y();
      EXPECT_NEAR(f.pressures[i], 1000.0 * 9.81 * depth, 2e-3 * 1000.0 * 9.81) << i;
      maxRho[k] = std::max(maxRho[k], static_cast<double>(f.densities[i]));
    }
  }
  // Linear: rho0 + rho0 g H / c0^2 = 1000 (1 + 9.81 * 0.99 / 25) = 1388; Tait is softer there.
  EXPECT_NEAR(maxRho[1], 1000.0 * (1.0 + 9.81 * 0.99 / 25.0), 1.0);
  EXPECT_LT(maxRho[0], maxRho[1] - 50.0);
}

}  // namespace
