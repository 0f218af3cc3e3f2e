// Validation of the DFSPH solver (Bender & Koschier 2015, 2017; sim/dfsph_solver.cpp):
// - still tanks (2D and 3D): the average density error stays under the configured bound, no
//   particle passes a wall or leaves, and the pressure at the floor, averaged over every step of
//   the settled window, is rho0 g H within 2 % (2D; 5 % in 3D, not yet the 2 %), and
//   so is the floor force per area (2D; 5 % in 3D);
// - the 2D dam break against Martin & Moyce (1952), Phil. Trans. R. Soc. A 244:312-324, Table 2
//   (surge front) and Table 6 (residual column height), from ../shared/data/: DFSPH meets the
//   tolerance the weakly compressible solver meets on the same geometry and resolution, which
//   this file measures too;
// - the large step: the weakly compressible solver at its largest Courant number (1.0) blows up
//   on that dam break, DFSPH at longer steps runs it through.
// Tolerances are justified in docs/validation.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "common/errors.h"
#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::ParticleFrame;
using sluice::sim::SimParams;
using sluice::sim::Simulation;
using sluice::sim::SolverMethod;
using sluice::sim::ViscosityType;

// The options of scenes/dam_break_3d_dfsph.json: 3D with h = dp (support 2 dp, as SPlisHSPlasH)
// and XSPH; 2D with h = 1.3 dp, since h = dp leaves a 2D particle 8 neighbours, too few for the
// pressure solve to keep a lattice in order, and laminar viscosity (docs/validation.md).
SimParams dfsphBase(int dim) {
  SimParams p;
  p.dimension = dim;
  p.method = SolverMethod::Dfsph;
  p.cfl = 0.8;
  if (dim == 3) {
    p.smoothingRatio = 1.0;
    p.boundaryLayers = 2;
    p.viscosity = ViscosityType::Xsph;
    p.xsphEpsilon = 0.01;
  } else {
    p.smoothingRatio = 1.3;
    p.boundaryLayers = 3;
    p.viscosity = ViscosityType::Laminar;
    p.laminarViscosity = 1e-3;
  }
  return p;
}

struct TankResult {
  double floorPressure = 0;  ///< Pa, bottom layer extrapolated to y = 0, mean over the window
  double floorSpread = 0;    ///< Pa, RMS over the window's steps of the same, about rho0 g H
  double expected = 0;       ///< rho0 g H
  double floorForcePressure = 0.0;  ///< |floor force| / floor area, Pa, mean over the window
  double kinetic = 0.0;             ///< kinetic energy per unit mass / (g H), mean over the window
  double topSpeed = 0.0;            ///< m/s, the largest particle speed in the window
  double maxAverageError = 0;
  std::size_t particles = 0, initial = 0;
  bool inside = true;
  std::string where;
};

// The pressure at the floor from the bottom particle layer: p_k + rho0 g y_k (the hydrostatic
// extrapolation over half a spacing), averaged over the middle half of the floor, away from the
// corners.
double floorPressure(const ParticleFrame& f, const SimParams& p, double width) {
  double sum = 0;
  int count = 0;
  for (std::size_t k = 0; k < f.size(); ++k) {
    const auto& x = f.positions[k];
    bool interior = x.y() < p.spacing;
    for (int d = 0; d < p.dimension; d += 2)
      interior = interior && x[d] > 0.25 * width && x[d] < 0.75 * width;
    if (!interior) continue;
    sum += f.pressures[k] + p.restDensity * 9.81 * x.y();
    ++count;
  }
  return count ? sum / count : 0.0;
}

// A still tank run step by step to `end`; every step after `settle` adds its floor pressure and
// floor force, weighted by its time step, to the window's mean. A DFSPH pressure is the
// multiplier of one step's solve and swings from step to step by tens of percent in a tank at
// rest (docs/validation.md), so a handful of frames sampled at fixed times (advanceTo, which
// also shortens the step before each frame) gives a mean that moves by several percent with any
// change of the solver; the mean over every step of the window is the pressure that holds the
// column up.
TankResult stillTank(int dim, double spacing, double height, double settle, double end) {
  SimParams p = dfsphBase(dim);
  p.spacing = spacing;
  p.boundaryForces = true;
  const double width = dim == 2 ? 0.4 : 0.2;
  p.container = Box{{0, 0, 0}, {width, 2.0 * height, dim == 3 ? width : 0.0}};
  p.fluid.push_back(
      {Box{{0, 0, 0}, {width, height, dim == 3 ? width : 0.0}}, Eigen::Vector3d::Zero()});
  const auto sim = Simulation::create(p);
  TankResult r;
  r.expected = p.restDensity * 9.81 * height;
  r.initial = sim->frame().size();
  const double tol = 0.5 * spacing;
  // The floor's boundary particles (below y = 0, corners included): the force the fluid exerts
  // on them over the floor area is the mean floor pressure.
  const Box floorBox{{-1, -1, -1}, {width + 1, 0, dim == 3 ? width + 1 : 0.0}};
  const double floorArea = dim == 3 ? width * width : width;
  double window = 0.0, pressureSum = 0.0, squareSum = 0.0, forceSum = 0.0, kineticSum = 0.0;
  while (sim->stats().time < end) {
    sim->step();
    const double t = sim->stats().time, dt = sim->stats().lastTimeStep;
    const ParticleFrame f = sim->frame();
    if (t > settle) {
      const double q = floorPressure(f, p, width);
      window += dt;
      pressureSum += dt * q;
      squareSum += dt * (q - r.expected) * (q - r.expected);
      forceSum += dt * std::abs(sim->boundaryForce(floorBox).force.y()) / floorArea;
      double kinetic = 0.0;
      for (const auto& v : f.velocities) {
        kinetic += 0.5 * v.squaredNorm();
        r.topSpeed = std::max(r.topSpeed, static_cast<double>(v.norm()));
      }
      kineticSum += dt * kinetic / (static_cast<double>(f.size()) * 9.81 * height);
    }
    for (std::size_t k = 0; k < f.size() && r.inside; ++k) {
      const auto& x = f.positions[k];
      for (int d = 0; d < dim; ++d) {
        if (x[d] < p.container.min[d] - tol || x[d] > p.container.max[d] + tol) {
          r.inside = false;
          std::ostringstream s;
          s << "particle " << k << " at t = " << t << ", axis " << d << ": " << x[d];
          r.where = s.str();
        }
      }
    }
  }
  const auto& st = sim->stats().dfsph;
  r.maxAverageError = st.density.errorMax;
  r.particles = sim->frame().size();
  r.floorPressure = pressureSum / window;
  r.floorSpread = std::sqrt(squareSum / window);
  r.floorForcePressure = forceSum / window;
  r.kinetic = kineticSum / window;
  std::printf(
      "tank %dD: %zu particles, %llu steps, density iterations mean %.2f max %d, "
      "average error mean %.2e max %.2e; over %.2f-%.2f s: floor pressure %.1f Pa vs %.1f Pa "
      "(%.2f %%, step-to-step RMS %.1f %%), floor force / area %.1f Pa (%.2f %%); kinetic "
      "energy %.2e M g H, top speed %.3f m/s\n",
      dim, r.particles, static_cast<unsigned long long>(sim->stats().steps),
      st.density.iterationsMean(), st.density.iterationsMax, st.density.errorMean(),
      st.density.errorMax, settle, end, r.floorPressure, r.expected,
      100.0 * (r.floorPressure / r.expected - 1.0), 100.0 * r.floorSpread / r.expected,
      r.floorForcePressure, 100.0 * (r.floorForcePressure / r.expected - 1.0), r.kinetic,
      r.topSpeed);
  return r;
}

TEST(DfsphStillTank, TwoD) {
  const TankResult r = stillTank(2, 0.01, 0.3, 0.5, 2.0);
  EXPECT_TRUE(r.inside) << r.where;
  EXPECT_EQ(r.particles, r.initial);
  EXPECT_LE(r.maxAverageError, dfsphBase(2).dfsph.maxDensityError);
  // The 2 % over the whole settled window (measured -1.29 %).
  EXPECT_NEAR(r.floorPressure, r.expected, 0.02 * r.expected);
  // The floor carries the weight: momentum, whatever the pressure field (measured -0.37 %).
  EXPECT_NEAR(r.floorForcePressure, r.expected, 0.02 * r.expected);
  // At rest: measured 1.1e-4 M g H (docs/validation.md).
  EXPECT_LT(r.kinetic, 1e-3);
}

TEST(DfsphStillTank, ThreeD) {
  const TankResult r = stillTank(3, 0.01, 0.15, 0.5, 2.0);
  EXPECT_TRUE(r.inside) << r.where;
  EXPECT_EQ(r.particles, r.initial);
  EXPECT_LE(r.maxAverageError, dfsphBase(3).dfsph.maxDensityError);
  // The 2 % (measured +0.08 % over 0.5-2 s; +3.31 % with the tank not at rest before the
  // wall's divergence term carried the mirrored factor, docs/validation.md).
  EXPECT_NEAR(r.floorPressure, r.expected, 0.02 * r.expected);
  // The floor carries the weight (measured -0.16 %; -2.50 % before).
  EXPECT_NEAR(r.floorForcePressure, r.expected, 0.02 * r.expected);
  // At rest: measured 2.6e-4 M g H, top speed 0.18 m/s; 1e-2 M g H and 1 m/s before the wall's
  // divergence term carried the mirror factor (docs/validation.md).
  EXPECT_LT(r.kinetic, 1e-3);
}

// ---- 2D dam break against Martin & Moyce (1952) -------------------------------------------------

struct Reference {
  std::vector<double> T, Z;
};

Reference readCsv(const std::string& name) {
  std::ifstream in(std::string(SLUICE_SHARED_DATA_DIR) + "/" + name);
  Reference r;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || !std::isdigit(static_cast<unsigned char>(line[0])))
      continue;
    std::istringstream s(line);
    double a = 0, b = 0;
    char comma = 0;
    s >> a >> comma >> b;
    r.T.push_back(a);
    r.Z.push_back(b);
  }
  return r;
}

// The geometry of scenes/dam_break_2d.json: column a = 0.25 m wide, 2a high, tank 1 m long.
constexpr double kA = 0.25;

SimParams damBreak2d(SimParams p, double spacing) {
  p.dimension = 2;
  p.spacing = spacing;
  p.container = Box{{0, 0, 0}, {1.0, 0.6, 0}};
  p.fluid.push_back({Box{{0, 0, 0}, {kA, 2 * kA, 0}}, Eigen::Vector3d::Zero()});
  return p;
}

// The surge front: the largest x among particles in the two layers nearest the floor (the toe,
// not spray), as in validation_dam_break_smoke.
double surgeFront(const ParticleFrame& f) {
  double front = 0.0;
  for (const auto& x : f.positions) {
    if (x.y() < 2.0 * f.spacing) front = std::max(front, static_cast<double>(x.x()));
  }
  return front;
}

struct FrontError {
  double rms = 0, max = 0;
  std::uint64_t steps = 0;
};

// RMS and maximum of Z_sim - Z_exp over the Table 2 points before the front reaches the far wall
// (Z = 4); T = t sqrt(2 g / a), Z = x / a. No time shift: an ideal release runs ahead of the
// experiment's gate, and both solvers are held to the same tolerance.
FrontError frontError(const SimParams& p) {
  const Reference ref = readCsv("martin_moyce_1952_front_n2_2.csv");
  EXPECT_GE(ref.T.size(), 10u);
  const auto sim = Simulation::create(p);
  const double scale = std::sqrt(2.0 * 9.81 / kA);
  FrontError e;
  int n = 0;
  for (std::size_t k = 0; k < ref.T.size(); ++k) {
    if (ref.Z[k] > 3.7) break;
    sim->advanceTo(ref.T[k] / scale);
    const double z = surgeFront(sim->frame()) / kA;
    const double d = z - ref.Z[k];
    e.rms += d * d;
    e.max = std::max(e.max, std::abs(d));
    ++n;
  }
  e.rms = std::sqrt(e.rms / std::max(1, n));
  e.steps = sim->stats().steps;
  return e;
}

TEST(DfsphDamBreak, SurgeFrontFollowsMartinMoyceAsWellAsWcsph) {
  constexpr double kSpacing = 0.00625;  // 40 x 80 particles, the resolution of the example scene
  SimParams w;
  w.threads = 2;
  const FrontError wcsph = frontError(damBreak2d(w, kSpacing));
  SimParams d = dfsphBase(2);
  d.laminarViscosity = 1e-5;
  d.threads = 2;
  const FrontError dfsph = frontError(damBreak2d(d, kSpacing));
  std::printf(
      "front vs Martin & Moyce: WCSPH rms %.3f max %.3f (%llu steps); DFSPH rms %.3f max "
      "%.3f (%llu steps)\n",
      wcsph.rms, wcsph.max, static_cast<unsigned long long>(wcsph.steps), dfsph.rms, dfsph.max,
      static_cast<unsigned long long>(dfsph.steps));
  // One tolerance for both solvers (docs/validation.md): RMS 0.3 and maximum 0.4 in Z = x / a
  // (measured: WCSPH 0.23 / 0.27, DFSPH 0.25 / 0.29; the ideal release runs ahead of the gate).
  EXPECT_LT(wcsph.rms, 0.3);
  EXPECT_LT(wcsph.max, 0.4);
  EXPECT_LT(dfsph.rms, 0.3);
  EXPECT_LT(dfsph.max, 0.4);
  // The point of DFSPH: far fewer steps.
  EXPECT_LT(10 * dfsph.steps, wcsph.steps);
}

// ---- stability at a large step ------------------------------------------------------------------

struct StabilityResult {
  bool blewUp = false;
  bool inside = true;      ///< none below the floor
  std::size_t beside = 0;  ///< outside the side walls (over their tops)
  std::size_t particles = 0;
  double maxAverageError = 0.0;
  std::string error;
  std::uint64_t steps = 0;
  double meanStep = 0.0;
  double time = 0.0;
};

StabilityResult runDamBreak(const SimParams& p, double end) {
  const auto sim = Simulation::create(p);
  StabilityResult r;
  try {
    sim->advanceTo(end);
  } catch (const sluice::NumericalError& e) {
    r.blewUp = true;
    r.error = e.what();
  }
  r.steps = sim->stats().steps;
  r.time = sim->stats().time;
  r.maxAverageError = sim->stats().dfsph.density.errorMax;
  const double tol = 0.5 * p.spacing;
  // None through the floor; beside the side walls only spray that went over their tops.
  const auto f = sim->frame();
  r.particles = f.size();
  for (const auto& x : f.positions) {
    r.inside = r.inside && x.y() >= p.container.min.y() - tol;
    if (x.x() < p.container.min.x() - tol || x.x() > p.container.max.x() + tol) ++r.beside;
  }
  r.meanStep = r.steps ? r.time / static_cast<double>(r.steps) : 0.0;
  return r;
}

// The issue: DFSPH stays stable where default-step WCSPH blew up (SPlisHSPlasH's dam break).
// Sluice's symplectic WCSPH is stable at Courant number 0.2 (stress_cfl); at the largest the
// scene format allows (1.0, five times that step) the 2D dam break of the Martin & Moyce test
// blows up when the surge hits the far wall (NumericalError, exit 3 from the CLI), while DFSPH
// runs the same second with steps several times longer still. The symplectic scheme is pinned:
// Beeman, the default integrator since session 4, was chosen because it is stable at CFL 1.0 on
// the dam break (docs/validation.md, "The defaults and the Pareto front").
TEST(DfsphStability, StableWhereWcsphAtItsLargestStepBlowsUp) {
  constexpr double kSpacing = 0.00625;
  SimParams w;
  w.threads = 2;
  w.integrator = sluice::sim::Integrator::Symplectic;
  w.cfl = 1.0;
  // Walls of 1.2 m: the run-up at the far wall (about 0.9 m) stays inside.
  auto tall = [&](SimParams p) {
    p = damBreak2d(p, kSpacing);
    p.container.max.y() = 1.2;
    return p;
  };
  const StabilityResult wcsph = runDamBreak(tall(w), 1.0);
  SimParams d = dfsphBase(2);
  d.laminarViscosity = 1e-5;
  d.threads = 2;
  const StabilityResult dfsph = runDamBreak(tall(d), 1.0);
  std::printf("WCSPH cfl 1: %s after %llu steps at t = %.4f s (mean step %.3g s): %s\n",
              wcsph.blewUp ? "blew up" : "stable", static_cast<unsigned long long>(wcsph.steps),
              wcsph.time, wcsph.meanStep, wcsph.error.c_str());
  std::printf(
      "DFSPH: %s, %llu steps (mean step %.3g s), %zu of %zu particles beside the walls %s\n",
      dfsph.blewUp ? "blew up" : "stable", static_cast<unsigned long long>(dfsph.steps),
      dfsph.meanStep, dfsph.beside, dfsph.particles, dfsph.error.c_str());
  EXPECT_TRUE(wcsph.blewUp);
  EXPECT_FALSE(dfsph.blewUp) << dfsph.error;
  EXPECT_EQ(dfsph.time, 1.0);
  EXPECT_TRUE(dfsph.inside);
  // The far-wall jet throws spray over the 1.2 m walls (measured at 1 s: 1 of 3199 particles
  // beside them, 1 more left the domain; docs/validation.md): a handful, not a leak.
  EXPECT_LT(dfsph.beside, dfsph.particles / 200);
  EXPECT_LE(dfsph.maxAverageError, d.dfsph.maxDensityError);
  // Longer steps than the WCSPH run that blew up (measured 6.3x).
  EXPECT_GT(dfsph.meanStep, 3.0 * wcsph.meanStep);
}

}  // namespace
