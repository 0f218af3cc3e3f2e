// Fluid hitting obstacles must never enter them: a dam-break column runs into a box and a
// cylinder (3D) or a box and a disc (2D, both boundary types), and at every sample (every
// 0.02 s) no fluid particle lies inside the nominal surface of any solid (signed distance < 0),
// no particle has been removed and the fluid count is unchanged, so the mass (count times the
// particle mass) is conserved exactly. The surge reaches the obstacles at about 2.4 m/s
// (sqrt(2 g H), H = 0.3 m).
#include <gtest/gtest.h>

#include <cstdio>

#include "sim/simulation.h"

namespace {

using namespace sluice::sim;

struct Outcome {
  int inside = 0;        ///< particle-samples inside a solid
  int crossedWalls = 0;  ///< particle-samples beyond the container walls or floor
  double closest = 1e9;  ///< smallest signed distance seen, m
  std::size_t removed = 0;
  std::size_t fluidStart = 0, fluidEnd = 0;
  int hits = 0;  ///< particle-samples within 1.5 spacings of an obstacle: the fluid got there
};

Outcome run(const SimParams& p, double end) {
  const auto sim = Simulation::create(p);
  Outcome o;
  o.fluidStart = sim->stats().fluidParticles;
  for (double t = 0.02; t <= end + 1e-9; t += 0.02) {
    sim->advanceTo(t);
    const ParticleFrame f = sim->frame();
    for (const auto& xf : f.positions) {
      const Eigen::Vector3d x = xf.cast<double>();
      for (int d = 0; d < p.dimension; ++d) {
        if (x[d] < p.container.min[d] || (d != 1 && x[d] > p.container.max[d])) ++o.crossedWalls;
      }
      for (const Obstacle& ob : p.obstacles) {
        const double sd = ob.signedDistance(x, p.dimension);
        o.closest = std::min(o.closest, sd);
        if (sd < 0.0) ++o.inside;
        if (sd < 1.5 * p.spacing) ++o.hits;
      }
    }
  }
  o.removed = sim->stats().removedParticles;
  o.fluidEnd = sim->stats().fluidParticles;
  return o;
}

void expectSealed(const Outcome& o, double dp, const char* what) {
  std::printf("%s: closest approach %.4f spacings, %d particle-samples near the obstacles\n", what,
              o.closest / dp, o.hits);
  EXPECT_GT(o.hits, 100) << what << ": the fluid never reached the obstacles";
  EXPECT_EQ(o.inside, 0) << what << ": closest signed distance " << o.closest;
  EXPECT_EQ(o.crossedWalls, 0) << what;
  EXPECT_EQ(o.removed, 0u) << what;
  EXPECT_EQ(o.fluidEnd, o.fluidStart) << what;
}

Obstacle box(Eigen::Vector3d lo, Eigen::Vector3d hi) {
  Obstacle o;
  o.box = Box{lo, hi};
  return o;
}

TEST(ObstacleImpact, BoxAndCylinder3D) {
  SimParams p;
  p.dimension = 3;
  p.spacing = 0.02;
  p.container = Box{{0, 0, 0}, {0.8, 0.4, 0.2}};
  p.fluid = {{Box{{0, 0, 0}, {0.2, 0.3, 0.2}}, Eigen::Vector3d::Zero()}};
  p.obstacles.push_back(box({0.32, 0, 0}, {0.42, 0.08, 0.1}));
  Obstacle cyl;
  cyl.shape = ObstacleShape::Cylinder;
  cyl.centre = {0.6, 0.06, 0.1};
  cyl.radius = 0.06;
  cyl.length = 0.2;
  cyl.axis = 2;
  p.obstacles.push_back(cyl);
  expectSealed(run(p, 0.6), p.spacing, "3D box + cylinder, dynamic");
}

SimParams scene2d() {
  SimParams p;
  p.dimension = 2;
  p.spacing = 0.01;
  p.container = Box{{0, 0, 0}, {0.8, 0.4, 0}};
  p.fluid = {{Box{{0, 0, 0}, {0.2, 0.3, 0}}, Eigen::Vector3d::Zero()}};
  p.obstacles.push_back(box({0.3, 0, 0}, {0.38, 0.06, 0}));
  Obstacle disc;
  disc.shape = ObstacleShape::Sphere;
  disc.centre = {0.58, 0.08, 0};
  disc.radius = 0.05;
  p.obstacles.push_back(disc);
  return p;
}

TEST(ObstacleImpact, BoxAndDisc2DDynamic) {
  const SimParams p = scene2d();
  expectSealed(run(p, 0.8), p.spacing, "2D box + disc, dynamic");
}

TEST(ObstacleImpact, BoxAndDisc2DRepulsive) {
  SimParams p = scene2d();
  p.boundaryType = BoundaryType::Repulsive;
  expectSealed(run(p, 0.8), p.spacing, "2D box + disc, repulsive");
}

}  // namespace
