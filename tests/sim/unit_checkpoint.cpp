// Restart checkpoints (Simulation::saveState / restoreState): a run that is saved after k steps
// and continued in a fresh Simulation must take exactly the steps the uninterrupted run takes,
// bit for bit, for every integrator (Verlet and Beeman carry history), in 2D and 3D, also with
// another thread count; and a state that does not fit the parameters is refused.
#include <gtest/gtest.h>

#include <cstring>
#include <functional>
#include <string>

#include "common/errors.h"
#include "sim/simulation.h"
#include "state_compare.h"

namespace {

using sluice::InputError;
using sluice::sim::Box;
using sluice::sim::FluidBlock;
using sluice::sim::Integrator;
using sluice::sim::SimParams;
using sluice::sim::Simulation;
using sluice::sim::SolverState;
using sluice::test::expectSameFrame;
using sluice::test::expectSameState;
using sluice::test::splitRun;

/// A small dam break: the column collapses, so particles change cells between steps and the
/// cell sort (which decides the order of every pair sum) is exercised.
SimParams damBreak(int dim, Integrator integrator) {
  SimParams p;
  p.dimension = dim;
  p.gravity = Eigen::Vector3d(0, -9.81, 0);
  p.spacing = dim == 3 ? 0.02 : 0.01;
  p.container = Box{{0, 0, 0}, {0.4, 0.3, dim == 3 ? 0.1 : 0.0}};
  FluidBlock block;
  block.box = Box{{0, 0, 0}, {0.1, 0.2, dim == 3 ? 0.1 : 0.0}};
  p.fluid.push_back(block);
  p.integrator = integrator;
  p.verletEulerEvery = 7;  // several Euler steps inside the test's span
  p.endTime = 1.0;
  return p;
}

struct Case {
  int dim;
  Integrator integrator;
  bool extras = false;  ///< MLS density filter, kernel correction, laminar + SPS viscosity
};

std::string caseName(const ::testing::TestParamInfo<Case>& info) {
  static constexpr const char* kNames[] = {"Symplectic", "PredictorCorrector", "Verlet", "Beeman"};
  return std::to_string(info.param.dim) + "d" + kNames[static_cast<int>(info.param.integrator)] +
         (info.param.extras ? "FilterCorrectionSps" : "");
}

class Checkpoint : public ::testing::TestWithParam<Case> {};

TEST_P(Checkpoint, ContinuationIsBitIdentical) {
  const Case c = GetParam();
  SimParams p = damBreak(c.dim, c.integrator);
  // Long enough for particles to change cells (about 0.07 s simulated, 2 cm of fall); the
  // Verlet Euler period (7) divides neither count.
  const int kBefore = c.dim == 2 ? 401 : 151, kAfter = c.dim == 2 ? 300 : 100;

  // Wall forces on for the symplectic cases: their boundary accelerations are state a probe
  // reads between steps.
  p.boundaryForces = c.integrator == Integrator::Symplectic;
  if (c.extras) {
    // Step-counted filter passes (every 13 steps: some before, some after the restart) and
    // the per-evaluation correction and eddy-viscosity arrays.
    p.densityFilter = sluice::sim::DensityFilter::Mls;
    p.densityFilterEvery = 13;
    p.kernelCorrection = true;
    p.viscosity = sluice::sim::ViscosityType::LaminarSps;
  }
  const auto split = splitRun(p, kBefore, kAfter);
  const auto &whole = split.whole, &first = split.first, &second = split.second;
  const SolverState& saved = split.saved;
  EXPECT_EQ(second->stats().steps, static_cast<std::uint64_t>(kBefore));
  EXPECT_EQ(second->stats().time, first->stats().time);
  if (p.boundaryForces) {
    const Box all{{-1, -1, -1}, {1, 1, 1}};
    const auto before = first->boundaryForce(all), after = second->boundaryForce(all);
    EXPECT_EQ(before.particles, after.particles);
    EXPECT_EQ(before.force, after.force);
    EXPECT_GT(before.force.norm(), 0.0);
  }
  for (int s = 0; s < kAfter; ++s)
    second->step();

  expectSameState(whole->saveState(), second->saveState());
  const auto a = whole->frame();
  expectSameFrame(a, second->frame());
  // The dam broke: particles moved and changed cells, so the saved internal order is not the
  // creation order any more (a continuation that ignored the order could not pass).
  const SolverState initial = Simulation::create(p)->saveState();
  EXPECT_FALSE(initial.find("id")->bytes == saved.find("id")->bytes);
  EXPECT_NE(Simulation::create(p)->frame().positions[0], a.positions[0]);
}

INSTANTIATE_TEST_SUITE_P(AllIntegrators, Checkpoint,
                         ::testing::Values(Case{2, Integrator::Symplectic},
                                           Case{2, Integrator::PredictorCorrector},
                                           Case{2, Integrator::Verlet}, Case{2, Integrator::Beeman},
                                           Case{2, Integrator::Verlet, true},
                                           Case{3, Integrator::Symplectic},
                                           Case{3, Integrator::Beeman}),
                         caseName);

std::string messageOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(CheckpointRestore, RefusesAStateOfOtherParameters) {
  const auto sim = Simulation::create(damBreak(2, Integrator::Symplectic));
  sim->step();
  const SolverState saved = sim->saveState();

  EXPECT_NE(messageOf([&] {
              Simulation::create(damBreak(2, Integrator::Verlet))->restoreState(saved);
            }).find("another integrator"),
            std::string::npos);
  EXPECT_NE(messageOf([&] {
              Simulation::create(damBreak(3, Integrator::Symplectic))->restoreState(saved);
            }).find("another dimension"),
            std::string::npos);
  SimParams wider = damBreak(2, Integrator::Symplectic);
  wider.container.max.x() = 0.5;
  EXPECT_NE(messageOf([&] { Simulation::create(wider)->restoreState(saved); }).find("boundary"),
            std::string::npos);

  // Damaged arrays: a missing one, a wrong count, a duplicated fluid id.
  SolverState missing = saved;
  missing.arrays.erase(missing.arrays.begin() + 5);
  EXPECT_NE(messageOf([&] {
              Simulation::create(damBreak(2, Integrator::Symplectic))->restoreState(missing);
            }).find("missing"),
            std::string::npos);
  SolverState shortVelocity = saved;
  for (auto& a : shortVelocity.arrays) {
    if (a.name == "velocity") {
      a.count -= 2;
      a.bytes.resize(a.bytes.size() - 8);
    }
  }
  EXPECT_NE(messageOf([&] {
              Simulation::create(damBreak(2, Integrator::Symplectic))->restoreState(shortVelocity);
            }).find("'velocity'"),
            std::string::npos);
  SolverState badId = saved;
  for (auto& a : badId.arrays) {
    if (a.name == "id") {
      // The last two fluid ids made equal.
      std::memcpy(a.bytes.data() + a.bytes.size() - 4, a.bytes.data() + a.bytes.size() - 8, 4);
    }
  }
  EXPECT_NE(messageOf([&] {
              Simulation::create(damBreak(2, Integrator::Symplectic))->restoreState(badId);
            }).find("fluid particle id"),
            std::string::npos);
}

}  // namespace
