// Obstacles and prescribed motion (sim/boundary.h): particle counts, spacing and shape of the
// generated boundary particles, the load-time checks, and the piston and flap kinematics.
//
// Counts: a box that is a whole number of spacings holds exactly its lattice points minus the
// interior deeper than `layers` spacings; curved shapes are checked against the shell volume
// divided by dp^d within 5 % (the lattice staircase of a 10-spacing radius changes the count by
// a few percent), and every particle must lie in the shell.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <tuple>

#include "sim/boundary.h"
#include "sim/params.h"
#include "sim/simulation.h"

namespace {

using namespace sluice::sim;
constexpr double kPi = 3.14159265358979323846;

Obstacle box(Eigen::Vector3d lo, Eigen::Vector3d hi) {
  Obstacle o;
  o.shape = ObstacleShape::Box;
  o.box = Box{lo, hi};
  return o;
}

double nearestDistance(const std::vector<Eigen::Vector3d>& x, std::size_t i) {
  double best = INFINITY;
  for (std::size_t j = 0; j < x.size(); ++j) {
    if (j != i) best = std::min(best, (x[i] - x[j]).norm());
  }
  return best;
}

TEST(ObstacleParticles, BoxIsAShellOfLatticePoints2D) {
  const Box container{{0, 0, 0}, {1, 1, 0}};
  const double dp = 0.02;
  const auto p = obstacleParticles({box({0.4, 0, 0}, {0.6, 0.2, 0})}, container, dp, 3, 2);
  // 10 x 10 lattice points, minus the 4 x 4 deeper than 3 spacings.
  EXPECT_EQ(p.positions.size(), 100u - 16u);
  for (std::size_t i = 0; i < p.positions.size(); ++i) {
    const Eigen::Vector3d& x = p.positions[i];
    EXPECT_EQ(x.z(), 0.0);
    EXPECT_GT(x.x(), 0.4);
    EXPECT_LT(x.x(), 0.6);
    EXPECT_GT(x.y(), 0.0);
    EXPECT_LT(x.y(), 0.2);
    // On the container's lattice: half a spacing off the grid lines.
    EXPECT_NEAR(std::fmod(x.x() / dp, 1.0), 0.5, 1e-6);
    EXPECT_NEAR(nearestDistance(p.positions, i), dp, 1e-9);
    EXPECT_EQ(p.body[i], 0);
  }
}

TEST(ObstacleParticles, BoxIsAShellOfLatticePoints3D) {
  const Box container{{0, 0, 0}, {1, 1, 1}};
  const auto p = obstacleParticles({box({0.2, 0, 0.2}, {0.4, 0.2, 0.4})}, container, 0.02, 3, 3);
  EXPECT_EQ(p.positions.size(), 1000u - 64u);
  // A thin box is solid.
  const auto thin =
      obstacleParticles({box({0.2, 0, 0.2}, {0.3, 0.04, 0.3})}, container, 0.02, 3, 3);
  EXPECT_EQ(thin.positions.size(), 5u * 2u * 5u);
}

TEST(ObstacleParticles, SphereAndDiscFillTheirShell) {
  const double dp = 0.01, r = 0.1;
  Obstacle s;
  s.shape = ObstacleShape::Sphere;
  s.centre = {0.5, 0.3, 0.5};
  s.radius = r;
  const auto p3 = obstacleParticles({s}, Box{{0, 0, 0}, {1, 1, 1}}, dp, 2, 3);
  const double shell3 = 4.0 / 3.0 * kPi * (std::pow(r, 3) - std::pow(r - 2 * dp, 3));
  EXPECT_NEAR(p3.positions.size() * dp * dp * dp, shell3, 0.05 * shell3);
  for (const auto& x : p3.positions) {
    const double d = (x - s.centre).norm();
    EXPECT_LE(d, r + 1e-9);
    EXPECT_GT(d, r - 2 * dp);
  }
  s.centre.z() = 0.0;
  const auto p2 = obstacleParticles({s}, Box{{0, 0, 0}, {1, 1, 0}}, dp, 2, 2);
  const double shell2 = kPi * (r * r - (r - 2 * dp) * (r - 2 * dp));
  EXPECT_NEAR(p2.positions.size() * dp * dp, shell2, 0.05 * shell2);
  for (const auto& x : p2.positions) {
    EXPECT_EQ(x.z(), 0.0);
    EXPECT_LE((x - s.centre).norm(), r + 1e-9);
  }
}

TEST(ObstacleParticles, CylinderAlongEachAxis) {
  const double dp = 0.01, r = 0.08, l = 0.2;
  const double shell = kPi * r * r * l - kPi * (r - 2 * dp) * (r - 2 * dp) * (l - 4 * dp);
  for (int axis = 0; axis < 3; ++axis) {
    SCOPED_TRACE(axis);
    Obstacle c;
    c.shape = ObstacleShape::Cylinder;
    c.centre = {0.5, 0.5, 0.5};
    c.radius = r;
    c.length = l;
    c.axis = axis;
    const auto p = obstacleParticles({c}, Box{{0, 0, 0}, {1, 1, 1}}, dp, 2, 3);
    // The lattice staircase of an 8-spacing radius: within 8 % of the shell volume.
    EXPECT_NEAR(p.positions.size() * dp * dp * dp, shell, 0.08 * shell);
    // Exactly the lattice points of the shell, counted over the whole container.
    std::size_t expected = 0;
    for (int i = 0; i < 100; ++i) {
      for (int j = 0; j < 100; ++j) {
        for (int k = 0; k < 100; ++k) {
          const Eigen::Vector3d x((i + 0.5) * dp, (j + 0.5) * dp, (k + 0.5) * dp);
          Eigen::Vector3d q = x - c.centre;
          const double along = std::abs(q[axis]);
          q[axis] = 0.0;
          const double across = q.norm();
          if (along > 0.5 * l || across > r) continue;
          if (along < 0.5 * l - 2 * dp && across < r - 2 * dp) continue;
          ++expected;
        }
      }
    }
    EXPECT_EQ(p.positions.size(), expected);
    for (const auto& x : p.positions) {
      EXPECT_LE(std::abs(x[axis] - 0.5), 0.5 * l);
      Eigen::Vector3d radial = x - c.centre;
      radial[axis] = 0.0;
      EXPECT_LE(radial.norm(), r + 1e-9);
      EXPECT_LE(c.signedDistance(x, 3), 1e-12);
      EXPECT_GT(c.signedDistance(x, 3), -2 * dp);
    }
  }
}

TEST(ObstacleParticles, OverlappingStaticObstaclesShareTheirPoints) {
  const Box container{{0, 0, 0}, {1, 1, 0}};
  const auto p = obstacleParticles(
      {box({0.2, 0, 0}, {0.4, 0.2, 0}), box({0.3, 0, 0}, {0.5, 0.2, 0})}, container, 0.02, 16, 2);
  std::set<std::pair<long, long>> seen;
  for (const auto& x : p.positions)
    EXPECT_TRUE(seen.insert({std::lround(x.x() / 0.01), std::lround(x.y() / 0.01)}).second);
  EXPECT_EQ(p.positions.size(), 15u * 10u);  // the union, 0.3 m x 0.2 m, solid
}

TEST(ObstacleParticles, SignedDistanceOfABox) {
  const Obstacle b = box({0, 0, 0}, {1, 2, 3});
  EXPECT_NEAR(b.signedDistance({0.5, 1, 1.5}, 3), -0.5, 1e-12);
  EXPECT_NEAR(b.signedDistance({2, 1, 1.5}, 3), 1.0, 1e-12);
  EXPECT_NEAR(b.signedDistance({2, 3, 1.5}, 3), std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(b.signedDistance({0.5, 1, 99}, 2), -0.5, 1e-12);  // z ignored in 2D
}

std::vector<std::string> check(const std::vector<Obstacle>& obstacles, int dim = 2) {
  std::vector<std::string> errors;
  const Box container{{0, 0, 0}, {1, 0.5, dim == 3 ? 0.5 : 0.0}};
  validateObstacles(obstacles, container, {Box{{0, 0, 0}, {0.3, 0.2, dim == 3 ? 0.5 : 0.0}}}, 0.01,
                    dim, errors);
  return errors;
}

TEST(ObstacleChecks, OverlapAndReachAreRejectedWithTheirPath) {
  EXPECT_TRUE(check({box({0.5, 0, 0}, {0.6, 0.1, 0})}).empty());
  // Touching the fluid block is fine, overlapping it is not.
  EXPECT_TRUE(check({box({0.3, 0, 0}, {0.4, 0.1, 0})}).empty());
  auto e = check({box({0.5, 0, 0}, {0.6, 0.1, 0}), box({0.25, 0, 0}, {0.4, 0.1, 0})});
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0], "/obstacles/1: overlaps the fluid block /fluid/0");
  e = check({box({0.95, 0, 0}, {1.05, 0.1, 0})});
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].rfind("/obstacles/0: extends outside the container", 0), 0u) << e[0];

  Obstacle disc;
  disc.shape = ObstacleShape::Sphere;
  disc.centre = {0.35, 0.1, 0};
  disc.radius = 0.06;  // reaches 0.29 < 0.3: into the block
  EXPECT_EQ(check({disc}).size(), 1u);
  disc.radius = 0.04;
  EXPECT_TRUE(check({disc}).empty());
  disc.radius = 0.004;  // thinner than a spacing: no particles
  EXPECT_EQ(check({disc}).size(), 1u);

  Obstacle cyl;
  cyl.shape = ObstacleShape::Cylinder;
  cyl.centre = {0.6, 0.1, 0.25};
  cyl.radius = 0.05;
  cyl.length = 0.2;
  EXPECT_EQ(check({cyl}, 2).size(), 1u);  // 2D: a disc is a sphere
  EXPECT_TRUE(check({cyl}, 3).empty());
  cyl.centre.x() = 0.34;  // disc reaches 0.29 in x, within the block's z range
  EXPECT_EQ(check({cyl}, 3).size(), 1u);
}

TEST(ObstacleChecks, MovingBodiesMustStayInside) {
  Obstacle piston = box({0.8, 0, 0}, {0.82, 0.3, 0});
  piston.motion.type = MotionType::Piston;
  piston.motion.axis = {1, 0, 0};
  piston.motion.amplitude = 0.1;
  EXPECT_TRUE(check({piston}).empty());
  piston.motion.amplitude = 0.2;  // reaches x = 1.02
  auto e = check({piston});
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].rfind("/obstacles/0: moves outside the container", 0), 0u) << e[0];

  Obstacle flap = box({0.9, 0, 0}, {0.92, 0.3, 0});
  flap.motion.type = MotionType::Flap;
  flap.motion.axis = {0, 0, 1};
  flap.motion.hinge = {0.91, 0, 0};
  flap.motion.amplitude = 10.0 * kPi / 180.0;
  for (const auto& e : check({flap}))
    ADD_FAILURE() << e;                        // swings +-0.052 m at the top
  flap.motion.amplitude = 30.0 * kPi / 180.0;  // 0.15 m at the top: through the wall
  EXPECT_EQ(check({flap}).size(), 1u);
  flap.motion.amplitude = 100.0 * kPi / 180.0;
  EXPECT_EQ(check({flap}).size(), 1u);
}

TEST(Motion, PistonSinusoidWithRampAndItsRate) {
  Motion m;
  m.type = MotionType::Piston;
  m.axis = {1, 0, 0};
  m.amplitude = 0.05;
  m.period = 0.8;
  m.ramp = 1.0;
  double s = 0, ds = 0;
  m.at(0.0, s, ds);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(ds, 0.0);  // the ramp starts the piston from rest
  m.at(2.2, s, ds);
  EXPECT_NEAR(s, 0.05 * std::sin(2 * kPi * 2.2 / 0.8), 1e-12);
  for (double t : {0.3, 0.77, 1.5, 3.1}) {
    double a, b, da;
    m.at(t - 1e-6, a, da);
    m.at(t + 1e-6, b, da);
    m.at(t, s, ds);
    EXPECT_NEAR(ds, (b - a) / 2e-6, 1e-6) << t;
  }
  m.at(2.2, s, ds);
  const RigidPose pose = poseAt(m, 2.2);
  EXPECT_NEAR((pose.apply({0.1, 0.2, 0.3}) - Eigen::Vector3d(0.1 + s, 0.2, 0.3)).norm(), 0.0,
              1e-12);
}

TEST(Motion, PistonTimeSeriesInterpolatesLinearly) {
  Motion m;
  m.type = MotionType::Piston;
  m.times = {0.0, 1.0, 3.0};
  m.displacements = {0.0, 0.1, -0.1};
  double s, ds;
  m.at(0.5, s, ds);
  EXPECT_NEAR(s, 0.05, 1e-12);
  EXPECT_NEAR(ds, 0.1, 1e-12);
  m.at(2.0, s, ds);
  EXPECT_NEAR(s, 0.0, 1e-12);
  EXPECT_NEAR(ds, -0.1, 1e-12);
  m.at(5.0, s, ds);
  EXPECT_NEAR(s, -0.1, 1e-12);
  EXPECT_EQ(ds, 0.0);
  double lo, hi;
  m.range(lo, hi);
  EXPECT_EQ(lo, -0.1);
  EXPECT_EQ(hi, 0.1);
}

TEST(Motion, FlapRotatesAboutItsHingeWithConsistentVelocity) {
  Motion m;
  m.type = MotionType::Flap;
  m.axis = {0, 0, 1};
  m.hinge = {1.0, 0.0, 0.0};
  m.amplitude = 0.2;
  m.period = 2.0;
  const Eigen::Vector3d x0(1.0, 0.5, 0.0);
  for (double t : {0.1, 0.6, 1.3}) {
    const RigidPose pose = poseAt(m, t);
    const Eigen::Vector3d x = pose.apply(x0);
    EXPECT_NEAR((x - m.hinge).norm(), 0.5, 1e-12);  // a rigid rotation about the hinge
    const Eigen::Vector3d ahead = poseAt(m, t + 1e-6).apply(x0);
    const Eigen::Vector3d behind = poseAt(m, t - 1e-6).apply(x0);
    EXPECT_NEAR((pose.velocityAt(x) - (ahead - behind) / 2e-6).norm(), 0.0, 1e-6) << t;
    double angle, rate;
    m.at(t, angle, rate);
    EXPECT_NEAR(std::atan2(-(x.x() - 1.0), x.y()), angle, 1e-12);
  }
}

TEST(ObstacleSolver, ObstacleParticlesAreBoundaryParticles) {
  SimParams p;
  p.dimension = 2;
  p.spacing = 0.02;
  p.container = Box{{0, 0, 0}, {1, 0.5, 0}};
  p.fluid = {{Box{{0, 0, 0}, {0.2, 0.2, 0}}, Eigen::Vector3d::Zero()}};
  const auto plain = Simulation::create(p);
  p.obstacles = {box({0.5, 0, 0}, {0.6, 0.1, 0})};
  const auto with = Simulation::create(p);
  EXPECT_EQ(with->stats().boundaryParticles, plain->stats().boundaryParticles + 25u);
  EXPECT_EQ(with->stats().fluidParticles, plain->stats().fluidParticles);
  // A rejected obstacle is an InputError naming it.
  p.obstacles = {box({0.1, 0, 0}, {0.3, 0.1, 0})};
  try {
    Simulation::create(p);
    FAIL() << "overlapping obstacle accepted";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("/obstacles/0"), std::string::npos) << e.what();
  }
}

}  // namespace
