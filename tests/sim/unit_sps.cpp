// Sub-particle-scale turbulence (Dalrymple & Rogers 2006, sim/sps.h): the stress vanishes with
// the strain (rigid motion), so the model is then exactly the laminar one; on a sine shear its
// eddy viscosity gives the analytic extra acceleration d/dy (2 nu_t S_xy).
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "noisy_patch.h"
#include "sim/simulation.h"
#include "sim/sps.h"

namespace {

using sluice::sim::SimParams;
using sluice::sim::Simulation;
using sluice::sim::ViscosityType;

TEST(Sps, StressIsZeroWithoutStrain) {
  // A rigid rotation: grad v antisymmetric, S = 0.
  Eigen::Matrix3d rot;
  rot << 0, -2, 1, 2, 0, -3, -1, 3, 0;
  const Eigen::Matrix3d t = sluice::sim::spsStressOverDensity<3, double>(rot, 0.12, 0.0066, 0.01);
  EXPECT_EQ(t, Eigen::Matrix3d::Zero());
  const Eigen::Matrix2d t2 =
      sluice::sim::spsStressOverDensity<2, double>(Eigen::Matrix2d::Zero(), 0.12, 0.0066, 0.01);
  EXPECT_EQ(t2, Eigen::Matrix2d::Zero());
}

TEST(Sps, StressOfASimpleShear) {
  // u = g y: S_xy = g/2, |S| = g, nu_t = (Cs D)^2 g, tau_xy/rho = nu_t g, trace part -(2/3) CI
  // D^2 g^2.
  Eigen::Matrix2d grad = Eigen::Matrix2d::Zero();
  const double g = 3.0, cs = 0.12, ci = 0.0066, d = 0.01;
  grad(0, 1) = g;
  const Eigen::Matrix2d t = sluice::sim::spsStressOverDensity<2, double>(grad, cs, ci, d);
  const double nuT = cs * cs * d * d * g;
  EXPECT_NEAR(t(0, 1), nuT * g, 1e-15);
  EXPECT_NEAR(t(1, 0), nuT * g, 1e-15);
  EXPECT_NEAR(t(0, 0), -2.0 / 3.0 * ci * d * d * g * g, 1e-15);
}

// With C_s = C_I = 0 the SPS stress is identically zero: the run must equal the laminar run to
// float rounding (the SPS variant sums its pairs in another order, so not bit for bit), which
// pins the SPS pass to add nothing else (no stray factor, no extra term).
TEST(Sps, ReducesToLaminarWithoutTurbulenceConstants) {
  auto run = [](ViscosityType type, double cs) {
    SimParams p = sluice::test::noisyPatchParams();
    p.viscosity = type;
    p.laminarViscosity = 1e-3;
    p.spsSmagorinsky = cs;
    p.spsBlin = 0.0;
    const auto sim = Simulation::create(p);
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(-0.3, 0.3);
    for (std::size_t i = 0; i < sim->stats().fluidParticles; ++i)
      sim->setFluidVelocity(i, Eigen::Vector3d(u(rng), u(rng), 0.0));
    for (int i = 0; i < 20; ++i)
      sim->step();
    return sim->frame();
  };
  auto maxDifference = [](const auto& a, const auto& b) {
    double d = 0;
    for (std::size_t i = 0; i < a.velocities.size(); ++i)
      d = std::max(d, static_cast<double>((a.velocities[i] - b.velocities[i]).norm()));
    return d;
  };
  const auto lam = run(ViscosityType::Laminar, 0.0);
  const auto sps = run(ViscosityType::LaminarSps, 0.0);
  const auto turbulent = run(ViscosityType::LaminarSps, 0.12);
  ASSERT_EQ(lam.velocities.size(), sps.velocities.size());
  const double same = maxDifference(lam, sps), different = maxDifference(lam, turbulent);
  std::printf("max |v| difference to laminar: Cs = 0: %.3g m/s, Cs = 0.12: %.3g m/s\n", same,
              different);
  // Velocities ~0.3 m/s: 1e-5 m/s is float rounding after 20 steps; the default Cs changes
  // the flow by far more, so the comparison can tell.
  EXPECT_LT(same, 1e-5);
  EXPECT_GT(different, 100 * same);
}

// u_x = A sin(k y): S_xy = A k cos(k y) / 2, |S| = A k |cos|, and the SPS force per mass
// d/dy(tau_xy/rho) = d/dy((Cs dp)^2 A^2 k^2 |cos| cos) = -2 (Cs dp)^2 A^2 k^3 |cos| sin, on top
// of the laminar -nu k^2 u. The Blin term is isotropic and constant along x: no x force.
TEST(Sps, EddyViscosityMatchesTheContinuumOnSineShear) {
  SimParams p = sluice::test::noisyPatchParams();
  p.viscosity = ViscosityType::LaminarSps;
  p.laminarViscosity = 1e-6;
  p.spsSmagorinsky = 0.5;  // large, so that the SPS term dominates the laminar one 100:1
  const auto sim = Simulation::create(p);
  const double amplitude = 0.2, k = 2.0 * std::numbers::pi / 0.2;
  const auto f0 = sim->frame();
  for (std::size_t i = 0; i < f0.positions.size(); ++i) {
    sim->setFluidVelocity(i, Eigen::Vector3d(amplitude * std::sin(k * f0.positions[i].y()), 0, 0));
  }
  sim->step();
  const double dt = sim->stats().lastTimeStep;
  const auto f1 = sim->frame();
  const double c = std::pow(p.spsSmagorinsky * p.spacing, 2);
  double num = 0, den = 0;
  int used = 0;
  for (std::size_t i = 0; i < f1.positions.size(); ++i) {
    const Eigen::Vector3f x = f0.positions[i];
    const double margin = 4.0 * 1.3 * p.spacing;
    if (x.x() < 0.3 + margin || x.x() > 0.7 - margin || x.y() < 0.3 + margin ||
        x.y() > 0.7 - margin)
      continue;
    const double s = std::sin(k * x.y()), co = std::cos(k * x.y());
    const double expected = -p.laminarViscosity * k * k * amplitude * s -
                            2.0 * c * amplitude * amplitude * k * k * k * std::abs(co) * s;
    // Where |cos| sin is small the relative error of the discrete term is large: skip.
    if (std::abs(co * s) < 0.3) continue;
    const double measured = (f1.velocities[i].x() - amplitude * s) / dt;
    num += measured * expected;
    den += expected * expected;
    ++used;
  }
  ASSERT_GT(used, 50);
  // Least-squares ratio; the velocity gradient is an SPH sum (a few % at kh = 0.41) and |cos|
  // has a kink the discrete sum rounds off: 15 % separates a right model from a factor 2.
  RecordProperty("ratio", std::to_string(num / den));
  std::printf("measured / continuum SPS acceleration: %.3f over %d particles\n", num / den, used);
  EXPECT_NEAR(num / den, 1.0, 0.15);
}

TEST(Sps, ConstantsAreValidated) {
  SimParams p = sluice::test::noisyPatchParams();
  p.viscosity = ViscosityType::LaminarSps;
  p.spsSmagorinsky = -0.1;
  p.spsBlin = 2.0;
  const auto errors = p.validate();
  ASSERT_EQ(errors.size(), 2u);
  EXPECT_NE(errors[0].find("/solver/viscosity/smagorinsky"), std::string::npos);
  EXPECT_NE(errors[1].find("/solver/viscosity/blin"), std::string::npos);
}

}  // namespace
