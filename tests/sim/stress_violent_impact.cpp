// Violent impact (issue 6, small CI version): a water block thrown at 6 m/s (Froude number 4.3
// on its 0.2 m height) slams into a box obstacle and the far wall of a 2D tank, for both
// boundary types, and a 3D block at 4 m/s hits a cylinder and the end wall. The run must
// complete (no NumericalError), no fluid particle may pass through a wall or into an obstacle
// at any sample (every 0.005 s), and no particle may be removed, so the fluid count and mass
// are conserved exactly. "Through" means past the first boundary layer: beyond a container face
// or inside an obstacle's surface by more than half a spacing (where the first layer of
// boundary particles sits); the deepest excursion seen is printed. The speed of sound is
// 10 times the impact speed (Mach 0.1), as the WCSPH rule of thumb asks for, and the walls
// are taller than the run-up v^2 / 2g, so that the jet cannot leave over the top of the open
// tank (it would then be removed, legitimately, as fluid leaving the domain).
#include <gtest/gtest.h>

#include <cstdio>

#include "sim/simulation.h"

namespace {

using namespace sluice::sim;

struct Outcome {
  int throughWall = 0, intoObstacle = 0;
  double deepestWall = 0.0, deepestObstacle = 0.0;  ///< m, beyond the face (positive: past it)
  int nearObstacle = 0;
  std::size_t fluidStart = 0, fluidEnd = 0, removed = 0;
};

Outcome run(const SimParams& p, double end) {
  const auto sim = Simulation::create(p);
  Outcome o;
  o.fluidStart = sim->stats().fluidParticles;
  const double limit = 0.5 * p.spacing;
  for (double t = 0.005; t <= end + 1e-9; t += 0.005) {
    sim->advanceTo(t);
    for (const auto& xf : sim->frame().positions) {
      const Eigen::Vector3d x = xf.cast<double>();
      for (int d = 0; d < p.dimension; ++d) {
        double past = p.container.min[d] - x[d];
        if (d != 1) past = std::max(past, x[d] - p.container.max[d]);
        o.deepestWall = std::max(o.deepestWall, past);
        if (past > limit) ++o.throughWall;
      }
      for (const Obstacle& ob : p.obstacles) {
        const double sd = ob.signedDistance(x, p.dimension);
        o.deepestObstacle = std::max(o.deepestObstacle, -sd);
        if (-sd > limit) ++o.intoObstacle;
        if (sd < 2.0 * p.spacing) ++o.nearObstacle;
      }
    }
  }
  o.fluidEnd = sim->stats().fluidParticles;
  o.removed = sim->stats().removedParticles;
  return o;
}

void expectContained(const Outcome& o, double dp, const char* what) {
  std::printf("%s: deepest past a wall face %.3f dp, into an obstacle %.3f dp\n", what,
              o.deepestWall / dp, o.deepestObstacle / dp);
  EXPECT_GT(o.nearObstacle, 50) << what << ": the fluid never hit the obstacle";
  EXPECT_EQ(o.throughWall, 0) << what;
  EXPECT_EQ(o.intoObstacle, 0) << what;
  EXPECT_EQ(o.removed, 0u) << what;
  EXPECT_EQ(o.fluidEnd, o.fluidStart) << what;
}

SimParams tank2d(BoundaryType type) {
  SimParams p;
  p.dimension = 2;
  p.spacing = 0.01;
  p.boundaryType = type;
  p.soundSpeed = 60.0;
  p.alpha = 0.05;
  p.densityDiffusion = 0.1;
  p.container = Box{{0, 0, 0}, {0.8, 2.0, 0}};  // walls above the run-up (v^2 / 2g = 1.8 m)
  p.fluid = {{Box{{0.02, 0, 0}, {0.22, 0.2, 0}}, Eigen::Vector3d(6.0, 0.0, 0.0)}};
  Obstacle wall;
  wall.box = Box{{0.45, 0, 0}, {0.5, 0.08, 0}};
  p.obstacles = {wall};
  return p;
}

TEST(ViolentImpact, ColumnAt6MetresPerSecond2DDynamic) {
  const SimParams p = tank2d(BoundaryType::Dynamic);
  expectContained(run(p, 0.25), p.spacing, "2D dynamic");
}

TEST(ViolentImpact, ColumnAt6MetresPerSecond2DRepulsive) {
  const SimParams p = tank2d(BoundaryType::Repulsive);
  expectContained(run(p, 0.25), p.spacing, "2D repulsive");
}

TEST(ViolentImpact, BlockAt4MetresPerSecond3D) {
  SimParams p;
  p.dimension = 3;
  p.spacing = 0.02;
  p.soundSpeed = 40.0;
  p.alpha = 0.05;
  p.densityDiffusion = 0.1;
  p.container = Box{{0, 0, 0}, {0.6, 1.0, 0.16}};  // run-up v^2 / 2g = 0.8 m
  p.fluid = {{Box{{0.0, 0, 0}, {0.16, 0.16, 0.16}}, Eigen::Vector3d(4.0, 0.0, 0.0)}};
  Obstacle cyl;
  cyl.shape = ObstacleShape::Cylinder;
  cyl.centre = {0.35, 0.15, 0.08};
  cyl.radius = 0.04;
  cyl.length = 0.3;
  cyl.axis = 1;
  p.obstacles = {cyl};
  expectContained(run(p, 0.2), p.spacing, "3D dynamic");
}

}  // namespace
