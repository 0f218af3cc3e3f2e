// SimParams::validate(): every bad field is reported with its scene-format JSON path, all at
// once; Simulation::create() refuses invalid parameters with all of them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "common/errors.h"
#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::SimParams;

SimParams damBreak2d() {
  SimParams p;
  p.dimension = 2;
  p.gravity = {0.0, -9.81, 0.0};
  p.container = Box{{0.0, 0.0, 0.0}, {1.0, 0.6, 0.0}};
  p.fluid.push_back({Box{{0.0, 0.0, 0.0}, {0.25, 0.5, 0.0}}, Eigen::Vector3d::Zero()});
  p.spacing = 0.005;
  return p;
}

bool mentions(const std::vector<std::string>& errors, const std::string& path) {
  return std::any_of(errors.begin(), errors.end(),
                     [&](const std::string& e) { return e.rfind(path + ": ", 0) == 0; });
}

std::string joined(const std::vector<std::string>& errors) {
  std::string s;
  for (const auto& e : errors)
    s += e + "\n";
  return s;
}

TEST(SimParams, ExampleScenesAreValid) {
  EXPECT_TRUE(damBreak2d().validate().empty()) << joined(damBreak2d().validate());
  SimParams p3;
  p3.container = Box{{0, 0, 0}, {0.8, 0.5, 0.3}};
  p3.fluid.push_back({Box{{0, 0, 0}, {0.2, 0.4, 0.3}}, Eigen::Vector3d::Zero()});
  p3.spacing = 0.01;
  EXPECT_TRUE(p3.validate().empty()) << joined(p3.validate());
}

TEST(SimParams, ReportsEveryBadFieldWithItsPathAtOnce) {
  SimParams p = damBreak2d();
  p.spacing = -0.01;
  p.cfl = 0.0;
  p.smoothingRatio = 0.5;
  p.restDensity = 0.0;
  p.soundSpeed = -3.0;
  p.taitGamma = 0.0;
  p.alpha = -0.1;
  p.beta = std::nan("");
  p.boundaryLayers = 0;
  p.endTime = 0.0;
  p.threads = -2;
  p.container.max = {-1.0, 0.6, 0.0};
  p.fluid.push_back({Box{{0.5, 0.1, 0}, {0.4, 0.2, 0}}, Eigen::Vector3d::Zero()});
  const auto errors = p.validate();
  for (const char* path :
       {"/solver/spacing", "/solver/cfl", "/solver/smoothing_ratio", "/physics/rest_density",
        "/physics/sound_speed", "/physics/tait_gamma", "/solver/viscosity/alpha",
        "/solver/viscosity/beta", "/solver/boundary_layers", "/time/end", "/threads",
        "/container/max", "/fluid/1/max"}) {
    EXPECT_TRUE(mentions(errors, path)) << path << " missing in:\n" << joined(errors);
  }
  // The message says what was wrong and the value found.
  EXPECT_TRUE(std::any_of(errors.begin(), errors.end(), [](const std::string& e) {
    return e == "/solver/viscosity/alpha: must be >= 0, got -0.1";
  })) << joined(errors);

  try {
    sluice::sim::Simulation::create(p);
    FAIL() << "create() must refuse invalid parameters";
  } catch (const sluice::InputError& e) {
    EXPECT_EQ(e.messages(), errors);
  }
}

TEST(SimParams, GeometryProblems) {
  SimParams p = damBreak2d();
  p.dimension = 4;
  EXPECT_TRUE(mentions(p.validate(), "/dimension"));

  p = damBreak2d();
  p.fluid[0].box.max = {1.2, 0.5, 0.0};  // beyond the container wall
  EXPECT_TRUE(mentions(p.validate(), "/fluid/0")) << joined(p.validate());

  p = damBreak2d();
  p.fluid.push_back({Box{{0.2, 0.0, 0.0}, {0.4, 0.2, 0.0}}, Eigen::Vector3d::Zero()});
  EXPECT_TRUE(mentions(p.validate(), "/fluid/1")) << "overlap: " << joined(p.validate());

  p = damBreak2d();
  p.fluid.clear();
  EXPECT_TRUE(mentions(p.validate(), "/fluid"));

  p = damBreak2d();
  p.fluid[0].box.max = {0.002, 0.5, 0.0};  // thinner than one spacing
  EXPECT_TRUE(mentions(p.validate(), "/fluid/0/max")) << joined(p.validate());

  p = damBreak2d();
  p.spacing = 1e-6;  // billions of particles: refused instead of exhausting memory
  EXPECT_TRUE(mentions(p.validate(), "/solver/spacing")) << joined(p.validate());

  p = damBreak2d();
  p.gravity = Eigen::Vector3d::Zero();  // no g: c0 cannot come from sqrt(2 g H)
  EXPECT_TRUE(mentions(p.validate(), "/physics/sound_speed"));
  p.soundSpeed = 20.0;
  EXPECT_TRUE(p.validate().empty()) << joined(p.validate());

  p = damBreak2d();
  p.gravity = {0.0, std::nan(""), 0.0};
  EXPECT_TRUE(mentions(p.validate(), "/gravity"));
}

TEST(SimParams, CreateReportsSoundSpeedAndTimeStep) {
  SimParams p = damBreak2d();
  p.spacing = 0.02;
  const auto sim = sluice::sim::Simulation::create(p);
  // c0 = 10 sqrt(2 g H), H = 0.5 m.
  EXPECT_NEAR(sim->soundSpeed(), 10.0 * std::sqrt(2.0 * 9.81 * 0.5), 1e-9);
  // The acoustic limit dominates at rest: dt = CFL h / c0 (the viscous term is 0 at rest), with
  // the default CFL 0.4.
  const double h = 1.3 * 0.02;
  EXPECT_DOUBLE_EQ(p.cfl, 0.4);
  EXPECT_NEAR(sim->estimateTimeStep(), 0.4 * h / sim->soundSpeed(),
              1e-3 * 0.4 * h / sim->soundSpeed());
  // 0.25 m / 0.02 m = 12.5 columns: the nearest whole number, 13, stretched to fill the block.
  EXPECT_EQ(sim->stats().fluidParticles, 13u * 25u);
  p.soundSpeed = 50.0;
  EXPECT_DOUBLE_EQ(sluice::sim::Simulation::create(p)->soundSpeed(), 50.0);
}

}  // namespace
