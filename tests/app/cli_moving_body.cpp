// Moving bodies end to end: `sluice run` of a small 2D scene whose piston (a time series,
// 0.2 m in 0.2 s) pushes into the water draws the piston at its pose in every frame: the piston
// colour sits at the rest position in frame 0 and 0.2 m further on (projected with the scene's
// camera) in the last frame, and not at the rest position any more. The example wave maker
// (scenes/wave_maker_2d.json) runs its first frames and reports its obstacles in `sluice check`.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "../render/render_test_util.h"
#include "app/scene.h"
#include "cli_util.h"
#include "render/gl/png_io.h"

namespace {

using namespace cli_test;

bool isColour(const std::uint8_t* p, const Eigen::Vector3f& linear) {
  for (int c = 0; c < 3; ++c) {
    const int want =
        static_cast<int>(std::lround(255.0f * sluice::render::test::encodeSrgb(linear[c])));
    if (std::abs(p[c] - want) > 3) return false;
  }
  return true;
}

TEST(CliMovingBody, PistonIsDrawnAtItsPoseInEveryFrame) {
  TempDir dir("moving_body");
  const fs::path scene = dir.path() / "piston.json";
  std::ofstream(scene) << R"({
    "dimension": 2,
    "container": {"min": [0, 0], "max": [1, 0.5]},
    "fluid": [{"min": [0.4, 0], "max": [1, 0.2]}],
    "obstacles": [{"min": [0.05, 0], "max": [0.1, 0.3], "color": [0.9, 0.1, 0.6],
                   "motion": {"type": "piston", "times": [0, 0.2], "displacements": [0, 0.2]}}],
    "solver": {"spacing": 0.02},
    "time": {"end": 0.2, "fps": 10},
    "output": {"width": 320, "height": 180}
  })";
  const auto r = runSluice("run piston.json -o out -q", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  const sluice::app::Scene s = sluice::app::loadScene(scene);
  const Eigen::Vector3f colour(0.9f, 0.1f, 0.6f);
  const auto first = sluice::render::readPng(dir.path() / "out" / "frames" / "frame_00000.png");
  const auto last = sluice::render::readPng(dir.path() / "out" / "frames" / "frame_00002.png");
  auto pixel = [&](const sluice::render::Image& image, float x, float y) {
    const Eigen::Vector2f q = sluice::render::test::project(s.view, {x, y, 0.0f});
    return image.pixel(static_cast<int>(q.x()), static_cast<int>(q.y()));
  };
  EXPECT_TRUE(isColour(pixel(first, 0.075f, 0.15f), colour));
  EXPECT_FALSE(isColour(pixel(first, 0.275f, 0.15f), colour));
  EXPECT_TRUE(isColour(pixel(last, 0.275f, 0.15f), colour));
  EXPECT_FALSE(isColour(pixel(last, 0.075f, 0.15f), colour));
  const auto run = nlohmann::json::parse(readFile(dir.path() / "out" / "run.json"));
  EXPECT_EQ(run["particles"]["removed"], 0) << run.dump(1);
  EXPECT_EQ(run["boundary"]["obstacles"], 1);
  EXPECT_EQ(run["boundary"]["moving"], 1);
  EXPECT_EQ(run["boundary"]["type"], "dynamic");
}

TEST(CliMovingBody, WaveMakerExampleRunsAndChecks) {
  TempDir dir("wave_maker");
  const std::string scene = quote(sourcePath("scenes/wave_maker_2d.json"));
  const auto check = runSluice("check " + scene, dir.path());
  ASSERT_EQ(check.code, 0) << check.err;
  EXPECT_NE(check.out.find("obstacles: 4 (1 moving)"), std::string::npos) << check.out;
  const auto r = runSluice("run " + scene + " -o wm -q --frames 0:2", dir.path());
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* f : {"frame_00000.png", "frame_00001.png", "frame_00002.png"})
    EXPECT_TRUE(fs::exists(dir.path() / "wm" / "frames" / f)) << f;
}

}  // namespace
