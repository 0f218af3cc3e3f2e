// DFSPH (sim/dfsph_solver.cpp) run state: two runs of one scene give the same particles bit for
// bit, on one thread and on two (every sum over particles has a fixed reduction order, and the
// average density error of such a sum decides when a solve stops); and a run saved after k steps
// (Simulation::saveState) and continued in a fresh Simulation on another thread count takes
// exactly the steps of the uninterrupted run, while a state of other parameters is refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>

#include "common/errors.h"
#include "sim/simulation.h"
#include "state_compare.h"

namespace {

using sluice::sim::Box;
using sluice::sim::ParticleFrame;
using sluice::sim::SimParams;
using sluice::sim::Simulation;
using sluice::sim::SolverMethod;
using sluice::sim::SolverState;
using sluice::sim::ViscosityType;
using sluice::test::expectSameFrame;
using sluice::test::expectSameState;
using sluice::test::splitRun;

/// A small 3D dam break with the options of scenes/dam_break_3d_dfsph.json (h = dp, XSPH): the
/// column collapses, so particles change cells and both solves iterate several times a step.
SimParams damBreak3d() {
  SimParams p;
  p.dimension = 3;
  p.method = SolverMethod::Dfsph;
  p.smoothingRatio = 1.0;
  p.boundaryLayers = 2;
  p.viscosity = ViscosityType::Xsph;
  p.xsphEpsilon = 0.01;
  p.cfl = 0.4;
  p.spacing = 0.0125;  // 3072 fluid particles: many ranges of every parallel loop
  p.container = Box{{0, 0, 0}, {0.4, 0.3, 0.2}};
  p.fluid.push_back({Box{{0, 0, 0}, {0.16, 0.2, 0.2}}, Eigen::Vector3d::Zero()});
  p.boundaryForces = true;
  return p;
}

ParticleFrame run(SimParams p, int threads, double end) {
  p.threads = threads;
  const auto sim = Simulation::create(p);
  sim->advanceTo(end);
  std::printf("%d thread(s): %llu steps\n", threads,
              static_cast<unsigned long long>(sim->stats().steps));
  return sim->frame();
}

TEST(DfsphDeterminism, RepeatedRunsAreBitIdentical) {
  const SimParams p = damBreak3d();
  const ParticleFrame a = run(p, 2, 0.3);
  const ParticleFrame b = run(p, 2, 0.3);
  expectSameFrame(a, b);
  // The column did collapse (the comparison is of a flow, not of a resting block).
  double front = 0.0;
  for (const auto& x : a.positions)
    front = std::max(front, static_cast<double>(x.x()));
  EXPECT_GT(front, 0.3);
}

TEST(DfsphDeterminism, OneAndTwoThreadsAreBitIdentical) {
  const SimParams p = damBreak3d();
  expectSameFrame(run(p, 1, 0.3), run(p, 2, 0.3));
}

TEST(DfsphCheckpoint, ContinuationIsBitIdentical) {
  SimParams p = damBreak3d();
  // 60 steps (about 0.1 s: the column is falling and particles change cells), then 40 more.
  constexpr int kBefore = 60, kAfter = 40;
  const auto split = splitRun(p, kBefore, kAfter);
  const auto &whole = split.whole, &first = split.first, &second = split.second;
  const SolverState& saved = split.saved;
  EXPECT_EQ(second->stats().steps, static_cast<std::uint64_t>(kBefore));
  EXPECT_EQ(second->stats().time, first->stats().time);
  EXPECT_EQ(second->estimateTimeStep(), first->estimateTimeStep());
  expectSameFrame(first->frame(), second->frame());
  // A wall-force probe sampled right after the restore sees what the saving run saw.
  const Box all{{-1, -1, -1}, {1, 1, 1}};
  const auto before = first->boundaryForce(all), after = second->boundaryForce(all);
  EXPECT_EQ(before.particles, after.particles);
  EXPECT_EQ(before.force, after.force);
  EXPECT_GT(before.force.norm(), 0.0);
  for (int s = 0; s < kAfter; ++s)
    second->step();

  expectSameState(whole->saveState(), second->saveState());
  expectSameFrame(whole->frame(), second->frame());
  const auto &a = whole->stats().dfsph, &b = second->stats().dfsph;
  EXPECT_EQ(a.density.iterationsTotal, b.density.iterationsTotal);
  EXPECT_EQ(a.divergence.iterations, b.divergence.iterations);
  EXPECT_EQ(whole->stats().meanDensityDeviation, second->stats().meanDensityDeviation);
  // The column fell: the saved internal order is not the creation order any more.
  const SolverState initial = Simulation::create(p)->saveState();
  EXPECT_FALSE(initial.find("id")->bytes == saved.find("id")->bytes);
}

std::string messageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const sluice::InputError& e) {
    return e.what();
  }
  return "";
}

TEST(DfsphCheckpoint, RefusesAStateOfOtherParameters) {
  const auto sim = Simulation::create(damBreak3d());
  sim->step();
  const SolverState saved = sim->saveState();

  SimParams wider = damBreak3d();
  wider.container.max.x() = 0.5;
  EXPECT_NE(messageOf([&] { Simulation::create(wider)->restoreState(saved); }).find("boundary"),
            std::string::npos);
  SimParams wcsph = damBreak3d();
  wcsph.method = SolverMethod::Wcsph;
  wcsph.viscosity = ViscosityType::Artificial;
  EXPECT_NE(
      messageOf([&] {
        Simulation::create(damBreak3d())->restoreState(Simulation::create(wcsph)->saveState());
      }).find("another solver method"),
      std::string::npos);
  EXPECT_NE(messageOf([&] { Simulation::create(wcsph)->restoreState(saved); }), "");
  SolverState badId = saved;
  for (auto& a : badId.arrays) {
    if (a.name == "id") std::memcpy(a.bytes.data() + 4, a.bytes.data(), 4);
  }
  EXPECT_NE(messageOf([&] {
              Simulation::create(damBreak3d())->restoreState(badId);
            }).find("fluid particle id"),
            std::string::npos);
  SolverState missing = saved;
  missing.arrays.erase(missing.arrays.begin() + 6);  // viscosity_term
  EXPECT_NE(
      messageOf([&] { Simulation::create(damBreak3d())->restoreState(missing); }).find("missing"),
      std::string::npos);
}

}  // namespace
