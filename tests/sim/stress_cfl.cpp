// Courant-number margin (issue 6, stability stress tests; the full sweep is bench_accuracy
// --case cfl_sweep, results in docs/validation.md). The dam break of scenes/dam_break_2d.json at
// a coarse a / dp = 10, through the wall impact and the run-up (t = 1 s), must stay stable for
// every integrator at twice the default Courant number: the default 0.2 then has at least a
// factor 2 of margin. Stable means what the bench means: no NumericalError, no fluid particle
// through a wall, and the density deviation below 30 % (the weakly compressible premise is a
// deviation of about 1 %; 30 % is a flow the model no longer describes).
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

class CflMargin : public ::testing::TestWithParam<Integrator> {};

TEST_P(CflMargin, TwiceTheDefaultCourantNumberIsStable) {
  const double defaultCfl = SimParams{}.cfl;
  ASSERT_EQ(defaultCfl, 0.2) << "the default changed: revisit the margin in docs/validation.md";
  const ImpactResult atDefault = run(GetParam(), defaultCfl);
  const ImpactResult atTwice = run(GetParam(), 2 * defaultCfl);
  for (const ImpactResult* r : {&atDefault, &atTwice}) {
    EXPECT_EQ(r->info.status, "ok");
    EXPECT_EQ(r->crossed, 0);
    EXPECT_LT(r->info.maxDensityDeviation, 0.3);
  }
  // A larger Courant number must actually mean larger steps (else the test proves nothing).
  EXPECT_LT(atTwice.info.steps, 0.7 * atDefault.info.steps);
}

INSTANTIATE_TEST_SUITE_P(Integrators, CflMargin,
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
