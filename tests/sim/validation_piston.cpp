// Piston wave maker, displaced volume (2D): a piston at the left end of a closed tank pushes
// slowly (a ramped time series, 0.2 m in 1 s, Froude number about 0.14) into a layer of water
// H = 0.2 m deep and L = 0.94 m long, then stops. Mass conservation and incompressibility give
// the new still-water level H' = H L / (L - S): the piston's swept area S H (per unit depth)
// must reappear as a rise of the free surface. The level is measured after 1 s of settling as
// the mean, over the columns of width dp farther than 0.1 m from both end walls, of the highest
// particle plus dp/2 (the particle's own half spacing), and the rise is compared with theory
// within 5 % (the weak compressibility, about g H / c0^2 = 0.5 % of the depth, and the residual
// sloshing measured below 2 % of the rise). Every fluid particle must stay in front of the
// piston face, and none may be removed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>

#include "sim/simulation.h"

namespace {

using namespace sluice::sim;

struct Level {
  double level = 0;  ///< m
  int behind = 0;    ///< particles at or behind the piston face
  std::size_t removed = 0;
};

Level measure(Simulation& sim, const SimParams& p, double face, double xFrom, double xTo) {
  const ParticleFrame f = sim.frame();
  std::map<long, double> top;
  Level l;
  for (const auto& x : f.positions) {
    if (x.x() <= face) ++l.behind;
    if (x.x() < xFrom || x.x() > xTo) continue;
    const long column = std::lround(std::floor(x.x() / p.spacing));
    auto [it, fresh] = top.emplace(column, x.y());
    if (!fresh) it->second = std::max(it->second, static_cast<double>(x.y()));
  }
  double sum = 0;
  for (const auto& [c, y] : top)
    sum += y + 0.5 * p.spacing;
  l.level = top.empty() ? 0.0 : sum / static_cast<double>(top.size());
  l.removed = sim.stats().removedParticles;
  return l;
}

SimParams tank(BoundaryType type) {
  SimParams p;
  p.dimension = 2;
  p.spacing = 0.01;
  p.boundaryType = type;
  p.alpha = 0.05;
  p.container = Box{{0, 0, 0}, {1.0, 0.5, 0}};
  p.fluid = {{Box{{0.06, 0, 0}, {1.0, 0.2, 0}}, Eigen::Vector3d::Zero()}};
  Obstacle piston;
  piston.box = Box{{0.02, 0, 0}, {0.06, 0.4, 0}};
  piston.motion.type = MotionType::Piston;
  piston.motion.axis = {1, 0, 0};
  // Smooth start and stop: the stroke follows a ramp sampled every 0.05 s.
  for (int i = 0; i <= 20; ++i) {
    const double t = 0.05 * i;
    piston.motion.times.push_back(t);
    piston.motion.displacements.push_back(0.2 * 0.5 * (1.0 - std::cos(M_PI * t)));
  }
  p.obstacles = {piston};
  return p;
}

void expectDisplacedVolume(BoundaryType type, const char* what) {
  const SimParams p = tank(type);
  const double H = 0.2, L = 0.94, S = 0.2;
  const auto sim = Simulation::create(p);
  const Level before = measure(*sim, p, 0.06, 0.16, 0.9);
  sim->advanceTo(2.0);
  const Level after = measure(*sim, p, 0.06 + S, 0.06 + S + 0.1, 0.9);
  const double expectedRise = H * L / (L - S) - H;
  const double rise = after.level - before.level;
  std::printf("%s: level before %.4f m, after %.4f m, rise %.4f m, theory %.4f m (%.1f %%)\n", what,
              before.level, after.level, rise, expectedRise,
              100.0 * (rise - expectedRise) / expectedRise);
  EXPECT_NEAR(before.level, H, 1e-6);
  EXPECT_NEAR(rise, expectedRise, 0.05 * expectedRise) << what;
  EXPECT_EQ(after.behind, 0) << what;
  EXPECT_EQ(after.removed, 0u) << what;
  EXPECT_EQ(sim->stats().fluidParticles, 94u * 20u);
}

TEST(Piston, DisplacedVolumeRaisesTheLevelDynamic) {
  expectDisplacedVolume(BoundaryType::Dynamic, "dynamic boundary");
}

}  // namespace
