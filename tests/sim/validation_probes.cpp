// Probes on flows with known answers (docs/probes.md; tolerances justified in
// docs/validation.md):
// - hydrostatic tank (2D and 3D, see /work/shared/data/README.md "Hydrostatic tank": still
//   water of depth H has p(y) = rho0 g (H - y)): after settling, a gauge reads H, point probes
//   read rho0 g (H - y), and the floor carries the weight of the water;
// - uniform flow: a block moving at U without gravity, read by a velocity probe it passes.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sim/probes.h"
#include "sim/simulation.h"

namespace {

using namespace sluice::sim;

struct TankResult {
  double gaugeError = 0;     // |elevation - H| / dp, worst over the samples of the last 0.25 s
  double pressureError = 0;  // |p - rho0 g (H - y)| / (rho0 g H), worst over points and samples
  double floorError = 0;     // |F_y - W| / W, mean force over the last 0.25 s
  double floorSide = 0;      // |F_x| / W of the mean force
  double wallsFx = 0;        // left wall + right wall horizontal force / W (they cancel)
  double leftWall = 0;       // mean |F_x| of the left wall over rho0 g H^2 / 2 (per unit depth)
  std::size_t floorParticles = 0;
};

TankResult hydrostaticTank(int dim) {
  const double width = 0.4, height = 0.3, depth = 0.1;
  const double dp = dim == 2 ? 0.01 : 0.02;
  SimParams p;
  p.dimension = dim;
  p.spacing = dp;
  p.alpha = 0.05;  // damps the start-up sloshing, as in validation_hydrostatic
  p.container = Box{{0, 0, 0}, {width, 0.45, dim == 3 ? depth : 0.0}};
  p.fluid = {{Box{{0, 0, 0}, {width, height, dim == 3 ? depth : 0.0}}, Eigen::Vector3d::Zero()}};
  p.boundaryForces = true;
  const double settle = 1.0, end = 1.25;
  std::vector<ProbeDef> probes;
  ProbeDef gauge;
  gauge.kind = ProbeKind::Gauge;
  gauge.name = "gauge";
  gauge.rate = 40;
  gauge.position = Eigen::Vector3d(0.5 * width, 0.0, 0.5 * depth);
  probes.push_back(gauge);
  for (double y : {0.05, 0.1, 0.15, 0.2}) {
    ProbeDef point;
    point.kind = ProbeKind::Point;
    char name[16];
    std::snprintf(name, sizeof name, "p%.2f", y);
    point.name = name;
    point.rate = 40;
    point.position = Eigen::Vector3d(0.5 * width, y, 0.5 * depth);
    probes.push_back(point);
  }
  // The floor: every boundary particle under the interior (all layers, corners included). The
  // walls: the layers behind x = 0 and x = width above the floor.
  const double big = 1.0;
  ProbeDef floor;
  floor.kind = ProbeKind::Force;
  floor.name = "floor";
  floor.rate = 40;
  floor.region = Box{{-big, -big, -big}, {width + big, 0.0, big}};
  probes.push_back(floor);
  ProbeDef left = floor, right = floor;
  left.name = "left";
  left.region = Box{{-big, 0.0, -big}, {0.0, big, big}};
  right.name = "right";
  right.region = Box{{width, 0.0, -big}, {width + big, big, big}};
  probes.push_back(left);
  probes.push_back(right);

  const auto sim = Simulation::create(p);
  ProbeRecorder rec(probes, dim, p.kernel, end);
  for (double t = rec.nextSampleTime(); std::isfinite(t); t = rec.nextSampleTime()) {
    sim->advanceTo(t);
    rec.sampleDue(*sim);
  }
  const double g = 9.81, rho0 = p.restDensity;
  const double weight = rho0 * g * height * width * (dim == 3 ? depth : 1.0);
  TankResult r;
  const auto& s = rec.series();
  Eigen::Vector3d floorMean = Eigen::Vector3d::Zero(), leftMean = floorMean, rightMean = floorMean;
  int n = 0;
  for (std::size_t k = 0; k < s[0].rows.size(); ++k) {
    const double t = s[0].rows[k][0];
    if (t < settle - 1e-9) continue;
    r.gaugeError = std::max(r.gaugeError, std::abs(s[0].rows[k][1] - height) / dp);
    for (std::size_t q = 1; q <= 4; ++q) {
      const double y = s[q].def.position.y();
      const double pressure = s[q].rows[k][1 + dim];
      r.pressureError = std::max(
          r.pressureError, std::abs(pressure - rho0 * g * (height - y)) / (rho0 * g * height));
    }
    for (int d = 0; d < dim; ++d) {
      floorMean[d] += s[5].rows[k][1 + d];
      leftMean[d] += s[6].rows[k][1 + d];
      rightMean[d] += s[7].rows[k][1 + d];
    }
    ++n;
  }
  floorMean /= n;
  leftMean /= n;
  rightMean /= n;
  r.floorError = std::abs(-floorMean.y() - weight) / weight;
  r.floorSide = std::abs(floorMean.x()) / weight;
  r.wallsFx = std::abs(leftMean.x() + rightMean.x()) / weight;
  r.leftWall = std::abs(leftMean.x()) / (0.5 * rho0 * g * height * height * (dim == 3 ? depth : 1));
  r.floorParticles = s[5].boundaryParticles;
  std::printf(
      "%dD tank: gauge %.3f dp, pressure %.4f rho0 g H, floor %.4f W (side %.2g), left wall %.3f "
      "of rho0 g H^2/2, walls net %.2g W\n",
      dim, r.gaugeError, r.pressureError, r.floorError, r.floorSide, r.leftWall, r.wallsFx);
  return r;
}

TEST(ProbesValidation, HydrostaticTank2D) {
  const TankResult r = hydrostaticTank(2);
  // Floor region: 3 layers under the 40 interior columns plus the 2 x 3 corner columns.
  EXPECT_EQ(r.floorParticles, 3u * 46u);
  EXPECT_LT(r.gaugeError, 0.5);
  EXPECT_LT(r.pressureError, 0.03);
  EXPECT_LT(r.floorError, 0.02);
  EXPECT_LT(r.floorSide, 1e-3);
  EXPECT_LT(r.wallsFx, 1e-3);
  EXPECT_NEAR(r.leftWall, 1.0, 0.1);
}

TEST(ProbesValidation, HydrostaticTank3D) {
  const TankResult r = hydrostaticTank(3);
  EXPECT_LT(r.gaugeError, 0.5);
  EXPECT_LT(r.pressureError, 0.04);
  EXPECT_LT(r.floorError, 0.03);
  EXPECT_LT(r.floorSide, 1e-3);
  EXPECT_LT(r.wallsFx, 1e-3);
  EXPECT_NEAR(r.leftWall, 1.0, 0.15);
}

TEST(ProbesValidation, UniformFlowVelocityProbe) {
  // No gravity, rest density: zero pressure and equal velocities, so no force acts and the
  // block translates at U exactly while it is far from the walls. A probe it passes reads U
  // (Shepard interpolation reproduces a constant); in air it reads NaN.
  SimParams p;
  p.dimension = 2;
  p.spacing = 0.01;
  p.gravity = Eigen::Vector3d::Zero();
  p.soundSpeed = 20.0;
  p.container = Box{{0, 0, 0}, {2.0, 1.0, 0}};
  const Eigen::Vector3d u(0.8, 0.3, 0.0);
  p.fluid = {{Box{{0.2, 0.3, 0}, {0.6, 0.6, 0}}, u}};
  ProbeDef probe;
  probe.kind = ProbeKind::Point;
  probe.name = "v";
  probe.rate = 20;
  probe.position = Eigen::Vector3d(0.6, 0.5, 0.0);
  ProbeDef front;
  front.kind = ProbeKind::Front;
  front.name = "front";
  front.rate = 20;
  const auto sim = Simulation::create(p);
  ProbeRecorder rec({probe, front}, 2, p.kernel, 0.5);
  for (double t = rec.nextSampleTime(); std::isfinite(t); t = rec.nextSampleTime()) {
    sim->advanceTo(t);
    rec.sampleDue(*sim);
  }
  const auto& v = rec.series()[0].rows;
  const auto& f = rec.series()[1].rows;
  ASSERT_EQ(v.size(), 11u);
  int inside = 0;
  for (std::size_t k = 0; k < v.size(); ++k) {
    const double t = v[k][0];
    // The front moves at U: x = 0.6 + U_x t (float positions: 1e-5 m).
    EXPECT_NEAR(f[k][1], 0.6 + u.x() * t, 1e-5) << t;
    // The block covers the probe when its trailing edge 0.2 + U_x t is behind 0.6 - 2h and its
    // lower edge 0.3 + U_y t below 0.5 - 2h.
    const bool covered = 0.2 + u.x() * t < 0.6 - 0.026 && 0.3 + u.y() * t < 0.5 - 0.026;
    if (covered && v[k][4] > 0.99) {
      ++inside;
      EXPECT_NEAR(v[k][1], u.x(), 1e-6) << t;
      EXPECT_NEAR(v[k][2], u.y(), 1e-6) << t;
      EXPECT_NEAR(v[k][3], 0.0, 1e-3) << "pressure at t = " << t;
    }
  }
  EXPECT_GE(inside, 3);
  // At t = 0 the probe sits on the block's right face (Shepard sum about 1/2).
  EXPECT_NEAR(v[0][4], 0.5, 0.05);
}

}  // namespace
