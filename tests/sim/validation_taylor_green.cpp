// Taylor-Green vortex at Re = U L / nu = 100 (the case of scenes/taylor_green_2d.json): a unit
// square periodic in x and y, u = -U cos(kx) sin(ky), v = U sin(kx) cos(ky), k = 2 pi / L, with
// the matching pressure. The exact solution decays as exp(-2 nu k^2 t) = exp(-8 pi^2 t / Re)
// (L = U = 1), so the maximum speed at t = 1 s is U exp(-0.790) = 0.454 U. Standard WCSPH tears
// the lattice at the hyperbolic stagnation points; particle shifting keeps it ordered.
// Tolerances and the measured errors: docs/validation.md, "Taylor-Green vortex".
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::FluidBlock;
using sluice::sim::ParticleShifting;
using sluice::sim::SimParams;
using sluice::sim::Simulation;

constexpr double kPi = std::numbers::pi;

struct Options {
  int perSide = 50;
  ParticleShifting shifting = ParticleShifting::Sun;
  double backgroundPressure = 0.0;
  sluice::sim::KernelType kernel = sluice::sim::KernelType::CubicSpline;
  double smoothingRatio = 1.3;
};

SimParams taylorGreen(const Options& o) {
  SimParams p;
  p.dimension = 2;
  p.gravity = Eigen::Vector3d::Zero();
  p.container = Box{{0, 0, 0}, {1, 1, 0}};
  p.periodic = {true, true, false};
  FluidBlock block;
  block.box = p.container;
  block.taylorGreenSpeed = 1.0;
  p.fluid = {block};
  p.spacing = 1.0 / o.perSide;
  p.smoothingRatio = o.smoothingRatio;
  p.kernel = o.kernel;
  p.soundSpeed = 10.0;  // 10 U: Mach 0.1
  p.viscosity = sluice::sim::ViscosityType::Laminar;
  p.laminarViscosity = 0.01;  // Re = 100
  p.shifting = o.shifting;
  p.backgroundPressure = o.backgroundPressure;
  p.endTime = 1.0;
  return p;
}

struct Sample {
  double t = 0;
  double maxSpeed = 0;   ///< largest particle speed / exact largest speed U exp(-2 nu k^2 t)
  double amplitude = 0;  ///< least-squares amplitude of the exact mode / the exact amplitude
  double l2 = 0;         ///< RMS of u - u_exact at the particles / U exp(-2 nu k^2 t)
};

std::vector<Sample> run(const Options& o, const std::vector<double>& times) {
  const SimParams p = taylorGreen(o);
  const auto sim = Simulation::create(p);
  const double k = 2.0 * kPi, nu = p.laminarViscosity;
  std::vector<Sample> out;
  for (double t : times) {
    sim->advanceTo(t);
    const auto f = sim->frame();
    const double decay = std::exp(-2.0 * nu * k * k * t);
    double maxSpeed = 0, num = 0, den = 0, err2 = 0;
    for (std::size_t i = 0; i < f.size(); ++i) {
      const double x = f.positions[i].x(), y = f.positions[i].y();
      const double ue = -std::cos(k * x) * std::sin(k * y);
      const double ve = std::sin(k * x) * std::cos(k * y);
      const double u = f.velocities[i].x(), v = f.velocities[i].y();
      maxSpeed = std::max(maxSpeed, std::hypot(u, v));
      num += u * ue + v * ve;
      den += ue * ue + ve * ve;
      err2 += (u - decay * ue) * (u - decay * ue) + (v - decay * ve) * (v - decay * ve);
    }
    Sample s;
    s.t = t;
    s.maxSpeed = maxSpeed / decay;
    s.amplitude = num / den / decay;
    s.l2 = std::sqrt(err2 / static_cast<double>(f.size())) / decay;
    out.push_back(s);
    std::printf("  t = %.2f: max speed / exact %.4f, amplitude / exact %.4f, RMS error %.4f\n", t,
                s.maxSpeed, s.amplitude, s.l2);
  }
  return out;
}

const std::vector<double> kTimes = {0.1, 0.2, 0.5, 1.0};

TEST(TaylorGreen, ShiftedVortexDecaysAtTheExactRate) {
  // Sun et al. (2017) shifting, 50 x 50 particles (the scene's resolution). Measured: the largest
  // speed within 1.3 % of U exp(-8 pi^2 t / Re) at every sample up to t = 1 s, the amplitude of
  // the exact mode within 0.3 %, the RMS velocity error 1.4-2.3 % of the exact largest speed.
  // Tolerances 3 %, 1 % and 4 % (docs/validation.md).
  const auto samples = run(Options{}, kTimes);
  for (const Sample& s : samples) {
    EXPECT_NEAR(s.maxSpeed, 1.0, 0.03) << "t = " << s.t;
    EXPECT_NEAR(s.amplitude, 1.0, 0.01) << "t = " << s.t;
    EXPECT_LT(s.l2, 0.04) << "t = " << s.t;
  }
  // Convergence: at 25 particles per side the RMS error at t = 1 s is 3.3 % against 1.4 %
  // (observed order 1.2); asserted: the finer run below 0.6 of the coarser.
  Options coarse;
  coarse.perSide = 25;
  const double e25 = run(coarse, {1.0}).back().l2;
  const double e50 = samples.back().l2;
  std::printf("RMS error at t = 1 s: %.4f (25 per side), %.4f (50), observed order %.2f\n", e25,
              e50, std::log(e25 / e50) / std::log(2.0));
  EXPECT_LT(e50, 0.6 * e25);
}

TEST(TaylorGreen, WithoutShiftingTheLatticeTears) {
  // The same vortex without shifting: within 0.2 % at t = 0.1 s, then the lattice opens at the
  // hyperbolic stagnation points and the mode has lost 63 % of its exact amplitude by t = 0.5 s
  // (the failure the test above would catch if shifting stopped acting).
  Options o;
  o.shifting = ParticleShifting::None;
  const auto samples = run(o, {0.1, 0.5});
  EXPECT_NEAR(samples[0].amplitude, 1.0, 0.01);
  EXPECT_LT(samples[1].amplitude, 0.7);
}

}  // namespace
