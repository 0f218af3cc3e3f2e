// Long still tank, small CI version (issue 6; the full version steps 100k times: bench_accuracy
// --case still_tank, results in docs/validation.md). A 0.42 m x 0.3 m tank at 10 particles over
// the depth, default options, stepped 20000 times (about 13 s simulated at the default CFL 0.4):
// no particle escapes or crosses a wall, no spurious current grows, the density stays near
// rest; and the same at twice the default Courant number (the margin: bench_accuracy --case
// still_tank_cfl finds Beeman within the bounds for 100k steps up to CFL 1.0, while the
// symplectic scheme already leaves them at 0.3).
//
// Bounds: kinetic energy below 1e-4 of M g H (M g H is the potential energy scale; a current of
// 1e-4 M g H moves at about 1.4 % of sqrt(g H)); density error below 2 % (hydrostatic
// compression at the floor with c0 = 10 sqrt(2 g H) is 0.5 %).
#include <gtest/gtest.h>

#include "bench/accuracy/cases.h"

namespace {

using namespace sluice::accuracy;

void expectStill(double cflFactor, double minSimulated) {
  TankSetup s;
  s.resolution = 10;
  SimParams p = tankParams(s);
  p.cfl *= cflFactor;
  const StillTankResult r = runStillTank(p, s, 20000, 500);
  EXPECT_EQ(r.info.status, "ok");
  EXPECT_EQ(r.info.steps, 20000u);
  EXPECT_EQ(r.info.removed, 0u);
  EXPECT_EQ(r.crossed, 0);
  EXPECT_LT(r.maxKineticRatio, 1e-4);
  EXPECT_LT(r.maxDensityError, 0.02);
  EXPECT_GT(r.simulatedTime, minSimulated);
  std::printf(
      "CFL %.2f: max KE / (M g H) %.3g, final %.3g, max density error %.4f, %.2f s "
      "simulated\n",
      p.cfl, r.maxKineticRatio, r.finalKineticRatio, r.maxDensityError, r.simulatedTime);
}

TEST(StillTank, TwentyThousandStepsStayStill) {
  expectStill(1.0, 10.0);
}

TEST(StillTank, TwentyThousandStepsAtTwiceTheDefaultCourantNumberStayStill) {
  expectStill(2.0, 20.0);
}

TEST(StillTank, TheBoundDetectsACurrent) {
  // The same tank started with a sideways current of 5 % of sqrt(g H) breaks the bound, so the
  // bound is not vacuous.
  TankSetup s;
  s.resolution = 10;
  SimParams p = tankParams(s);
  p.fluid[0].velocity = Eigen::Vector3d(0.05 * std::sqrt(9.81 * 0.3), 0, 0);
  const StillTankResult r = runStillTank(p, s, 1000, 500);
  EXPECT_GT(r.maxKineticRatio, 1e-4);
}

}  // namespace
