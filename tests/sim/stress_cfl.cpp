// Courant-number margin (issue 6, stability stress tests; the full sweep is bench_accuracy
// --case cfl_sweep, results in docs/validation.md). The dam break of scenes/dam_break_2d.json at
// a coarse a / dp = 10, through the wall impact and the run-up (t = 1 s), must stay stable with
// the default options (Beeman) at the default Courant number and at twice it, so the default has
// at least a factor 2 of margin; and every integrator must be stable at 0.2 and 0.4, the range
// the bench found stable for all four (symplectic to 0.4, predictor-corrector 0.5, Verlet 0.6,
// Beeman 1.0). Stable means what the bench means: no NumericalError, no fluid particle through a
// wall, and the density deviation below 30 % (the weakly compressible premise is a deviation of
// about 1 %; 30 % is a flow the model no longer describes).
#include <gtest/gtest.h>

#include "bench/accuracy/cases.h"

namespace {

using namespace sluice::accuracy;
using sluice::sim::Integrator;

ImpactResult run(Integrator integrator, double cfl) {
  DamBreakSetup s;
  s.resolution = 10;
  s.tankLength = 4;  // the 1 m tank of the scene: the front hits the far wall at t ~ 0.3 s
  SimParams p = damBreakParams(s);
  p.container.max.y() = 0.6;
  p.integrator = integrator;
  p.cfl = cfl;
  ImpactSetup is;
  is.endTime = 1.0;
  return runImpact(p, is, 0.02);
}

void expectStable(const ImpactResult& r) {
  EXPECT_EQ(r.info.status, "ok");
  EXPECT_EQ(r.crossed, 0);
  EXPECT_LT(r.info.maxDensityDeviation, 0.3);
}

TEST(CflMargin, TheDefaultsAreStableAtTwiceTheDefaultCourantNumber) {
  const SimParams defaults;
  ASSERT_EQ(defaults.cfl, 0.4) << "the default changed: revisit the margin in docs/validation.md";
  const ImpactResult atDefault = run(defaults.integrator, defaults.cfl);
  const ImpactResult atTwice = run(defaults.integrator, 2 * defaults.cfl);
  expectStable(atDefault);
  expectStable(atTwice);
  // A larger Courant number must actually mean larger steps (else the test proves nothing).
  EXPECT_LT(atTwice.info.steps, 0.7 * atDefault.info.steps);
}

class CflRange : public ::testing::TestWithParam<Integrator> {};

TEST_P(CflRange, StableAtPointTwoAndPointFour) {
  const ImpactResult low = run(GetParam(), 0.2);
  const ImpactResult high = run(GetParam(), 0.4);
  expectStable(low);
  expectStable(high);
  EXPECT_LT(high.info.steps, 0.7 * low.info.steps);
}

INSTANTIATE_TEST_SUITE_P(Integrators, CflRange,
                         ::testing::Values(Integrator::Symplectic, Integrator::PredictorCorrector,
                                           Integrator::Verlet, Integrator::Beeman));

TEST(CflMargin, AnAbsurdCourantNumberWithoutSoundSpeedMarginFails) {
  // The criterion can fail: the largest allowed Courant number with a speed of sound at the
  // free-fall speed (Mach ~ 1) does not pass it.
  DamBreakSetup s;
  s.resolution = 10;
  s.tankLength = 4;
  SimParams p = damBreakParams(s);
  p.container.max.y() = 0.6;
  p.cfl = 1.0;
  p.soundSpeedFactor = 1.0;
  ImpactSetup is;
  is.endTime = 1.0;
  const ImpactResult r = runImpact(p, is, 0.02);
  EXPECT_FALSE(r.info.status == "ok" && r.crossed == 0 && r.info.maxDensityDeviation < 0.3);
}

}  // namespace
