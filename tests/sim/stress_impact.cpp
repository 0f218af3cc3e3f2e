// Violent impact, small CI version (issue 6; full version: bench_accuracy --case impact). A
// 0.2 m x 0.2 m column thrown at 5 and 10 m/s against the wall of a 1 m x 1.5 m tank (speed of
// sound 10 times the impact speed): the run completes, no fluid particle passes through a wall
// or the floor (more than half a spacing past its face, below the wall top), and the fluid mass is
// conserved exactly: at 5 m/s at most 1 % leaves the domain with the spray; at 10 m/s the thin
// run-up jet (faster than the impact, it climbs past 7 m) leaves the domain over the top (four tank
// heights above it) and the few particles it carries are counted as removed, none is lost
// uncounted.
#include <gtest/gtest.h>

#include "bench/accuracy/cases.h"

namespace {

using namespace sluice::accuracy;

void expectContained(double speed, double resolution, int dimension, double maxRemoved) {
  ImpactSetup s;
  s.speed = speed;
  s.resolution = resolution;
  s.endTime = dimension == 3 ? 0.2 : 0.4;
  const SimParams p = impactParams(s, dimension);
  const ImpactResult r = runImpact(p, s);
  EXPECT_EQ(r.info.status, "ok") << speed << " m/s";
  EXPECT_EQ(r.crossed, 0) << speed << " m/s";
  EXPECT_EQ(r.unaccounted, 0) << speed << " m/s";
  EXPECT_LE(static_cast<double>(r.info.removed), maxRemoved * r.info.particles) << speed << " m/s";
  if (maxRemoved == 0) {
    EXPECT_EQ(r.massChange, 0.0) << speed << " m/s";
  }
  // It was an impact: the water ran up the wall well above the column's height.
  EXPECT_GT(r.maxHeight, 0.4) << speed << " m/s";
  std::printf(
      "%dD %.0f m/s: %zu particles, %llu steps, run-up to %.2f m, %zu removed, max "
      "density dev %.3f\n",
      dimension, speed, r.info.particles, static_cast<unsigned long long>(r.info.steps),
      r.maxHeight, r.info.removed, r.maxDensityDeviation);
}

TEST(ViolentImpact, FiveMetresPerSecond2D) {
  // The run-up jet climbs to about three wall heights; up to 1 % of the column may fall outside
  // the walls with its spray (measured: none on an Intel Xeon, 2 of 400 on an AMD EPYC, the same
  // code: the jet's tip is chaotic). No wall is crossed either way.
  expectContained(5.0, 20, 2, 0.01);
}
TEST(ViolentImpact, TenMetresPerSecond2D) {
  // Up to 5 % of the column may leave with the run-up jet and the spray over the 1.5 m walls
  // (measured: 2.0 % with the symplectic scheme at CFL 0.2, 3.5 % with the Beeman defaults;
  // outflow of a thin jet tip, not a leak: docs/validation.md, "Violent impact").
  expectContained(10.0, 20, 2, 0.05);
}
TEST(ViolentImpact, FiveMetresPerSecond3D) {
  expectContained(5.0, 6, 3, 0.0);
}

}  // namespace
