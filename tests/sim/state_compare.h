#pragma once

// What the checkpoint and determinism tests share: bit-for-bit comparisons of particle frames
// and solver states, and the split run (saved after k steps, continued in a fresh Simulation on
// another thread count) that a continuation is compared against.

#include <gtest/gtest.h>

#include <memory>

#include "sim/simulation.h"

namespace sluice::test {

/// Bit-equal frames: positions, velocities, densities and pressures of every particle.
inline void expectSameFrame(const sim::ParticleFrame& a, const sim::ParticleFrame& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a.positions[i], b.positions[i]) << "particle " << i;
    ASSERT_EQ(a.velocities[i], b.velocities[i]) << "particle " << i;
    ASSERT_EQ(a.densities[i], b.densities[i]) << "particle " << i;
    ASSERT_EQ(a.pressures[i], b.pressures[i]) << "particle " << i;
  }
}

/// Byte-equal states: every array's name, type, count and bytes.
inline void expectSameState(const sim::SolverState& a, const sim::SolverState& b) {
  ASSERT_EQ(a.arrays.size(), b.arrays.size());
  for (std::size_t i = 0; i < a.arrays.size(); ++i) {
    const auto& x = a.arrays[i];
    const auto& y = b.arrays[i];
    EXPECT_EQ(x.name, y.name);
    EXPECT_EQ(x.type, y.type) << x.name;
    EXPECT_EQ(x.count, y.count) << x.name;
    EXPECT_TRUE(x.bytes == y.bytes) << x.name << " differs";
  }
}

/// A run cut after `before` steps. `whole` has run `before + after` steps on two threads;
/// `first` ran `before` steps on two threads and `saved` is its state; `second` is a fresh
/// Simulation on one thread restored from `saved`, for the caller to check and to step on.
struct SplitRun {
  std::unique_ptr<sim::Simulation> whole, first, second;
  sim::SolverState saved;
};

inline SplitRun splitRun(sim::SimParams p, int before, int after) {
  SplitRun r;
  p.threads = 2;
  r.whole = sim::Simulation::create(p);
  for (int s = 0; s < before + after; ++s)
    r.whole->step();
  r.first = sim::Simulation::create(p);
  for (int s = 0; s < before; ++s)
    r.first->step();
  r.saved = r.first->saveState();
  // The continuation runs on one thread: the state may not depend on the thread count.
  p.threads = 1;
  r.second = sim::Simulation::create(p);
  r.second->restoreState(r.saved);
  return r;
}

}  // namespace sluice::test
