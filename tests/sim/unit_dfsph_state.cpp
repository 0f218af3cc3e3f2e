// DFSPH (sim/dfsph_solver.cpp) run state: two runs of one scene give the same particles bit for
// bit, on one thread and on two (every sum over particles has a fixed reduction order, and the
// average density error of such a sum decides when a solve stops).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::ParticleFrame;
using sluice::sim::SimParams;
using sluice::sim::Simulation;
using sluice::sim::SolverMethod;
using sluice::sim::ViscosityType;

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

void expectSameFrame(const ParticleFrame& a, const ParticleFrame& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.positions[i], b.positions[i]) << "particle " << i;
    ASSERT_EQ(a.velocities[i], b.velocities[i]) << "particle " << i;
    ASSERT_EQ(a.densities[i], b.densities[i]) << "particle " << i;
    ASSERT_EQ(a.pressures[i], b.pressures[i]) << "particle " << i;
  }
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

}  // namespace
