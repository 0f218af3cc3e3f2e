// Physics smoke test on a coarse 2D dam break (the geometry of scenes/dam_break_2d.json, after
// Martin & Moyce 1952: a column a = 0.25 m wide and 2a high against the wall x = 0 of a 1 m tank):
// mass conservation, containment, a monotone surge front, bounded density error, and numerical
// failures that name what went wrong.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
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

constexpr double kSpacing = 0.0125;  // 20 x 40 = 800 fluid particles: coarse on purpose

SimParams damBreak(int threads = 0) {
  SimParams p;
  p.dimension = 2;
  p.container = Box{{0.0, 0.0, 0.0}, {1.0, 0.6, 0.0}};
  p.fluid.push_back({Box{{0.0, 0.0, 0.0}, {0.25, 0.5, 0.0}}, Eigen::Vector3d::Zero()});
  p.spacing = kSpacing;
  p.threads = threads;
  return p;
}

// The surge front: the largest x among fluid particles within the two particle layers nearest
// the floor (y < 2 dp), i.e. the toe of the surge, not spray above it.
double surgeFront(const ParticleFrame& f) {
  double front = -std::numeric_limits<double>::infinity();
  for (const auto& x : f.positions) {
    if (x.y() < 2.0 * f.spacing) front = std::max(front, static_cast<double>(x.x()));
  }
  return front;
}

TEST(DamBreakSmoke, ConservesMassStaysInsideAndTheFrontAdvances) {
  const auto sim = Simulation::create(damBreak());
  const ParticleFrame start = sim->frame();
  ASSERT_EQ(start.size(), 800u);
  // Three layers under the floor and behind both walls, corners included: the 86 x 51 lattice
  // (80 + 2 x 3 columns, 48 + 3 rows) minus the 80 x 48 interior.
  EXPECT_EQ(sim->stats().boundaryParticles, 86u * 51u - 80u * 48u);
  const double mass0 = start.particleMass * static_cast<double>(start.size());
  const Box& c = start.container;
  // Fluid particles start half a spacing from the walls and the first boundary layer sits half a
  // spacing behind the wall plane: a particle deeper than half a spacing past the wall would be
  // among the boundary particles, i.e. through the wall.
  const double tol = 0.5 * kSpacing;

  double lastFront = surgeFront(start);
  EXPECT_NEAR(lastFront, 0.25 - 0.5 * kSpacing, 1e-6);
  double maxDeviationBeforeImpact = 0.0;
  for (int i = 1; i <= 80; ++i) {  // 0.01 s apart, up to 0.8 s: impact at x = 1 m and run-up
    const double t = 0.01 * i;
    sim->advanceTo(t);
    ASSERT_EQ(sim->stats().time, t) << "advanceTo must land exactly on t";
    const ParticleFrame f = sim->frame();
    ASSERT_EQ(f.size(), start.size()) << "t = " << t;
    EXPECT_EQ(sim->stats().removedParticles, 0u);
    EXPECT_NEAR(f.particleMass * static_cast<double>(f.size()), mass0, 1e-12 * mass0);
    for (std::size_t k = 0; k < f.size(); ++k) {
      const auto& x = f.positions[k];
      ASSERT_GE(x.x(), c.min.x() - tol) << "particle " << k << " through the wall x = 0, t = " << t;
      ASSERT_LE(x.x(), c.max.x() + tol) << "particle " << k << " through the wall x = 1, t = " << t;
      ASSERT_GE(x.y(), c.min.y() - tol) << "particle " << k << " through the floor, t = " << t;
      ASSERT_TRUE(std::isfinite(f.densities[k]) && std::isfinite(f.pressures[k]));
    }
    if (t <= 0.3 + 1e-9) {
      const double front = surgeFront(f);
      EXPECT_GE(front, lastFront) << "the surge front went back at t = " << t;
      lastFront = front;
      maxDeviationBeforeImpact = sim->stats().maxDensityDeviation;
    }
  }
  // By 0.3 s the toe has run well over a column width (Martin & Moyce: Z/a ~ 3 at
  // T = t sqrt(2g/a) ~ 2.7, i.e. x ~ 0.75 m; an ideal release runs ahead of the experiment).
  EXPECT_GT(lastFront, 0.6);
  EXPECT_LT(lastFront, 1.0);
  // Weak compressibility with c0 = 10 sqrt(2 g H): density errors of order 1/10^2 = 1 %.
  EXPECT_LT(maxDeviationBeforeImpact, 0.05);
  EXPECT_LT(sim->stats().meanDensityDeviation, 0.01);
  EXPECT_LT(sim->stats().maxDensityDeviation, 0.25) << "bounded through the wall impact";
  EXPECT_GT(sim->stats().steps, 1000u);
  EXPECT_GT(sim->stats().minTimeStep, 0.0);
  for (const char* stage : {"neighbours", "forces", "boundaries", "integrate"}) {
    EXPECT_GT(sim->stats().stageSeconds.at(stage), 0.0) << stage;
  }
}

TEST(DamBreakSmoke, SameResultOnOneAndTwoThreads) {
  // Every particle sums its own neighbours in a fixed order: the thread count cannot change the
  // state, bit for bit.
  const auto one = Simulation::create(damBreak(1));
  const auto two = Simulation::create(damBreak(2));
  for (int i = 0; i < 200; ++i) {
    one->step();
    two->step();
  }
  const ParticleFrame a = one->frame(), b = two->frame();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(a.time, b.time);
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a.positions[k], b.positions[k]) << k;
    ASSERT_EQ(a.densities[k], b.densities[k]) << k;
  }
}

TEST(DamBreakSmoke, InjectedNaNIsReportedWithStepTimeParticleAndQuantity) {
  const auto sim = Simulation::create(damBreak());
  sim->advanceTo(0.01);
  const ParticleFrame good = sim->frame();
  sim->setFluidVelocity(123, Eigen::Vector3d(std::nan(""), 0.0, 0.0));
  try {
    sim->step();
    FAIL() << "a NaN velocity must raise NumericalError";
  } catch (const sluice::NumericalError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("step "), std::string::npos) << m;
    EXPECT_NE(m.find("t = 0.01 s"), std::string::npos) << m;
    EXPECT_NE(m.find("fluid particle "), std::string::npos) << m;
    EXPECT_TRUE(m.find("velocity") != std::string::npos ||
                m.find("position") != std::string::npos || m.find("time step") != std::string::npos)
        << m;
    EXPECT_NE(m.find("nan"), std::string::npos) << m;
  }
  // The failing step was not committed: the last good state is the one before it, except for
  // the injected velocity itself.
  const ParticleFrame last = sim->lastGoodFrame();
  ASSERT_EQ(last.size(), good.size());
  EXPECT_EQ(last.time, good.time);
  for (std::size_t k = 0; k < last.size(); ++k) {
    ASSERT_EQ(last.positions[k], good.positions[k]) << k;
  }
  EXPECT_THROW(sim->setFluidVelocity(800, Eigen::Vector3d::Zero()), sluice::InputError);
}

TEST(DamBreakSmoke, AbsurdParametersBlowUpIntoNumericalError) {
  // Valid on paper, absurd in practice: a speed of sound far below the flow speed (Mach >> 1),
  // no viscosity and the largest allowed CFL number. The pressure can no longer hold the column
  // and the state runs away; the solver must stop with a NumericalError, not produce garbage.
  SimParams p = damBreak();
  p.soundSpeed = 0.05;
  p.cfl = 1.0;
  p.alpha = 0.0;
  p.gravity = {0.0, -981.0, 0.0};
  const auto sim = Simulation::create(p);
  try {
    sim->advanceTo(1.0);
    FAIL() << "an absurd parameter set must end in NumericalError";
  } catch (const sluice::NumericalError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("blow-up"), std::string::npos) << m;
    EXPECT_NE(m.find("fluid particle "), std::string::npos) << m;
  }
  EXPECT_LT(sim->stats().time, 1.0);
}

/// (T, Z) rows of a Martin & Moyce table in ../shared/data (comment lines start with '#').
std::vector<std::pair<double, double>> readTable(const std::string& name) {
  std::ifstream in(std::string(SLUICE_SHARED_DATA_DIR) + "/" + name);
  EXPECT_TRUE(in.good()) << name;
  std::vector<std::pair<double, double>> rows;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line[0] == 'T' || line[0] == 't') continue;
    std::stringstream ss(line);
    double a = 0, b = 0;
    char comma = 0;
    if (ss >> a >> comma >> b) rows.emplace_back(a, b);
  }
  return rows;
}

// Residual column height at the back wall: the highest fluid particle within two spacings of
// the wall x = 0 (the column's top there).
double columnHeight(const ParticleFrame& f) {
  double top = 0.0;
  for (const auto& x : f.positions) {
    if (x.x() < 2.0 * f.spacing) top = std::max(top, static_cast<double>(x.y()));
  }
  return top;
}

TEST(DamBreak, FollowsMartinAndMoyce1952) {
  // Martin & Moyce (1952), Phil. Trans. R. Soc. A 244:312, tables 2 and 6 (column of width a and
  // height 2a; ../shared/data/README.md), against the geometry of scenes/dam_break_2d.json:
  // a = 0.25 m in a 1 m tank, dp = a / 40 (the scene's spacing), default options. The front is
  // the toe (surgeFront(): the largest x among particles within two spacings of the floor); the
  // height is the top of the fluid within two spacings of the back wall, plus half a spacing
  // (particles are centres; the free surface lies about dp/2 above the top centres). Each
  // experimental time is compared with the simulation at that time, shifted once by the gate
  // delay (README: the experiment lags an instantaneous release); the shift is fitted once over
  // the front data (a scan of 0 .. 0.1 s in 2.5 ms steps), not per point. The height is compared
  // without a shift.
  const double a = 0.25, g = 9.81, dp = a / 40.0;
  SimParams p = damBreak();
  p.spacing = dp;
  const auto sim = Simulation::create(p);
  const auto front = readTable("martin_moyce_1952_front_n2_2.csv");
  const auto height = readTable("martin_moyce_1952_height_n2_2.csv");
  ASSERT_GE(front.size(), 10u);
  ASSERT_GE(height.size(), 10u);
  // Sample the simulation every 2.5 ms up to T = 3.4 (front) / tau = 4.2 (height).
  const double tEnd = 4.2 / std::sqrt(g / a);
  std::vector<double> ts, fronts, heights;
  for (double t = 0.0; t <= tEnd + 1e-9; t += 0.0025) {
    sim->advanceTo(t);
    const ParticleFrame f = sim->frame();
    ts.push_back(t);
    fronts.push_back(surgeFront(f) / a);
    heights.push_back((columnHeight(f) + 0.5 * dp) / (2.0 * a));
  }
  auto at = [&](const std::vector<double>& v, double t) {
    if (t <= 0) return v.front();
    const double k = t / 0.0025;
    const std::size_t i = std::min(static_cast<std::size_t>(k), ts.size() - 2);
    const double w = k - static_cast<double>(i);
    return (1 - w) * v[i] + w * v[i + 1];
  };
  // The front before it reaches the far wall at Z = 4 (x = 1 m): Z from 1.1 to 3.67.
  auto frontError = [&](double shift, bool print) {
    double worst = 0;
    for (const auto& [T, Z] : front) {
      if (Z > 3.7) continue;
      const double t = T / std::sqrt(2.0 * g / a) - shift;
      const double z = at(fronts, t);
      if (print) std::printf("front T %.2f: Z exp %.2f sim %.3f\n", T, Z, z);
      worst = std::max(worst, std::abs(z - Z));
    }
    return worst;
  };
  double bestShift = 0, best = frontError(0, false);
  for (double shift = 0.0; shift <= 0.1 + 1e-12; shift += 0.0025) {
    const double e = frontError(shift, false);
    if (e < best) {
      best = e;
      bestShift = shift;
    }
  }
  const double unshifted = frontError(0, true);
  double worstHeight = 0, worstHeightUnshifted = 0;
  for (const auto& [tau, H] : height) {
    if (tau > 4.2 + 1e-9) continue;  // the end of the sampled span
    const double t = tau / std::sqrt(g / a);
    const double h = at(heights, t - bestShift);
    std::printf("height tau %.2f: H exp %.2f sim %.3f (unshifted %.3f)\n", tau, H, h,
                at(heights, t));
    worstHeight = std::max(worstHeight, std::abs(h - H));
    worstHeightUnshifted = std::max(worstHeightUnshifted, std::abs(at(heights, t) - H));
  }
  std::printf(
      "front: worst |Z - Z_exp| %.3f unshifted, %.3f with the fitted shift %.4f s; "
      "height: worst |H - H_exp| %.3f unshifted, %.3f shifted\n",
      unshifted, best, bestShift, worstHeightUnshifted, worstHeight);
  EXPECT_EQ(sim->stats().removedParticles, 0u);
  // Tolerances (docs/validation.md): the ideal release runs ahead of the experiment, most
  // at the start; after the one fitted shift the front stays within 0.15 a of the measurements
  // (reached 0.08 a at a shift of 0.020 s), without it within 0.35 a (reached 0.28 a). The
  // column height needs no shift: within 0.08 (of 2a) unshifted (reached 0.06).
  EXPECT_LT(best, 0.15);
  EXPECT_LT(unshifted, 0.35);
  EXPECT_GT(bestShift, 0.0) << "the experiment lags the ideal release";
  EXPECT_LT(bestShift, 0.06);
  EXPECT_LT(worstHeightUnshifted, 0.08);
}

}  // namespace
