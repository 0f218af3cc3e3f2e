// Repulsive boundary particles (Monaghan 1994), still tank (2D): a 0.3 m column at rest in a
// 0.4 m wide tank whose floor and walls act only through the Lennard-Jones-like force, settled
// for 1.5 s. No fluid particle may reach the wall surfaces (the container faces: the first
// boundary layer sits half a spacing behind them and repels within one spacing), none may be
// removed, and the pressure, averaged in horizontal bins of two spacings over the central half
// of the tank from 3 spacings below the surface to 3 spacings above the floor, must match
// rho0 g (H - y) within 4 % of rho0 g H, with H the initial water top. Measured 2.9 %: the
// dynamic-boundary tank's 3 % plus a margin, since the near-wall particles lack the wall's share
// of every kernel sum and the lowest bins carry that deficit (docs/validation.md). The settled
// fluid must be at rest: the largest speed below 2 % of sqrt(g H).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "sim/simulation.h"

namespace {

using namespace sluice::sim;

TEST(RepulsiveBoundary, StillTankHydrostatic2D) {
  SimParams p;
  p.dimension = 2;
  p.spacing = 0.01;
  p.alpha = 0.05;
  p.boundaryType = BoundaryType::Repulsive;
  const double width = 0.4, height = 0.3, dp = p.spacing;
  p.container = Box{{0, 0, 0}, {width, 0.45, 0}};
  p.fluid = {{Box{{0, 0, 0}, {width, height, 0}}, Eigen::Vector3d::Zero()}};
  const auto sim = Simulation::create(p);
  int crossed = 0;
  double lowest = 1e9;
  for (double t = 0.1; t <= 1.5 + 1e-9; t += 0.1) {
    sim->advanceTo(t);
    for (const auto& x : sim->frame().positions) {
      if (x.x() <= 0.0 || x.x() >= width || x.y() <= 0.0) ++crossed;
      lowest = std::min(lowest, static_cast<double>(x.y()));
    }
  }
  const ParticleFrame f = sim->frame();
  const double g = 9.81, rho0 = p.restDensity;
  const int bins = static_cast<int>(height / (2 * dp));
  std::vector<double> sum(bins, 0.0);
  std::vector<int> count(bins, 0);
  double maxSpeed = 0.0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const Eigen::Vector3f x = f.positions[i];
    maxSpeed = std::max(maxSpeed, static_cast<double>(f.velocities[i].norm()));
    if (x.x() < 0.25 * width || x.x() > 0.75 * width) continue;
    const int b = static_cast<int>(x.y() / (2 * dp));
    if (b < 0 || b >= bins) continue;
    sum[b] += f.pressures[i];
    count[b] += 1;
  }
  double worst = 0.0;
  for (int b = 0; b < bins; ++b) {
    const double y = (b + 0.5) * 2 * dp;
    if (y < 3 * dp || y > height - 3 * dp || count[b] == 0) continue;
    worst = std::max(worst,
                     std::abs(sum[b] / count[b] - rho0 * g * (height - y)) / (rho0 * g * height));
  }
  std::printf(
      "repulsive still tank: worst pressure error %.4f of rho0 g H, max speed %.4f m/s, "
      "lowest particle %.2f spacings above the floor\n",
      worst, maxSpeed, lowest / dp);
  EXPECT_EQ(crossed, 0);
  EXPECT_EQ(sim->stats().removedParticles, 0u);
  EXPECT_LT(worst, 0.04);
  EXPECT_LT(maxSpeed, 0.02 * std::sqrt(g * height));
}

}  // namespace
