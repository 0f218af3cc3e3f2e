// Golden images: small renders of a 3D and a 2D scene compared with committed PNGs, so a change
// to shading, camera or container drawing is seen and reviewed. Metric: same size, mean
// absolute difference <= 0.5 levels and at most 1 % of pixels off by more than 8 levels (room
// for another LLVM/Mesa rasterising edges slightly differently; on the reference build the
// images are identical). To accept a deliberate change, re-run with SLUICE_UPDATE_GOLDEN=1 and
// commit the PNGs under tests/render/golden/. A failing run writes the actual image next to the
// test's working folder as <name>_actual.png.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "render/common/image_diff.h"
#include "render/gl/png_io.h"
#include "render/gl/renderer.h"
#include "render_test_util.h"

namespace sluice::render {
namespace {

namespace fs = std::filesystem;

void checkGolden(const std::string& name, const Image& actual) {
  const fs::path golden =
      fs::path(SLUICE_SOURCE_DIR) / "tests" / "render" / "golden" / (name + ".png");
  const char* update = std::getenv("SLUICE_UPDATE_GOLDEN");
  if (update != nullptr && std::string(update) == "1") {
    writePng(golden, actual);
    std::printf("updated %s\n", golden.string().c_str());
    return;
  }
  ASSERT_TRUE(fs::exists(golden)) << golden << " missing; create it with SLUICE_UPDATE_GOLDEN=1";
  const Image expected = readPng(golden);
  const ImageDiff diff = compareImages(actual, expected, 8);
  const double allowedPixels = 0.01 * actual.width * actual.height;
  const bool ok = diff.sameSize && diff.meanAbs <= 0.5 && diff.differingPixels <= allowedPixels;
  if (!ok) writePng(fs::current_path() / (name + "_actual.png"), actual);
  EXPECT_TRUE(diff.sameSize) << name << ": size differs";
  EXPECT_LE(diff.meanAbs, 0.5) << name;
  EXPECT_LE(static_cast<double>(diff.differingPixels), allowedPixels)
      << name << ": max difference " << diff.maxAbs;
}

TEST(RenderGolden, SphereOverFloor) {
  View view;
  view.width = 192;
  view.height = 108;
  view.camera.position = {1.4f, 0.9f, 2.4f};
  view.camera.target = {0.0f, -0.35f, 0.0f};
  view.containerMin = {-0.8f, -1.0f, -0.8f};
  view.containerMax = {0.8f, 0.0f, 0.8f};
  Renderer renderer(view.width, view.height);
  checkGolden("sphere_over_floor",
              renderer.renderMesh(test::uvSphere({0.0f, -0.4f, 0.0f}, 0.55f, 64, 32), view));
}

TEST(RenderGolden, DiscColumn2d) {
  View view;
  view.width = 192;
  view.height = 120;
  view.camera.position = {0.5f, 0.3f, 1.6f};
  view.camera.target = {0.5f, 0.3f, 0.0f};
  view.camera.fovYDegrees = 40.0f;
  view.containerMin = {0.0f, 0.0f, 0.0f};
  view.containerMax = {1.0f, 0.6f, 0.0f};
  std::vector<Eigen::Vector3f> centres;
  for (int j = 0; j < 25; ++j) {
    for (int i = 0; i < 12; ++i)
      centres.emplace_back(0.01f + 0.02f * i, 0.01f + 0.02f * j, 0.0f);
  }
  Renderer renderer(view.width, view.height);
  checkGolden("disc_column_2d", renderer.renderDiscs(centres, 0.015f, view));
}

TEST(RenderGolden, MetricSeesARealChange) {
  // The metric must catch what the golden test is for: the same frame with another water colour
  // fails it, the same frame passes it exactly.
  View view;
  view.width = 96;
  view.height = 54;
  view.camera.position = {0.0f, 0.0f, 3.0f};
  view.drawContainer = false;
  Renderer renderer(view.width, view.height);
  const Mesh sphere = test::uvSphere({0.0f, 0.0f, 0.0f}, 0.8f, 48, 24);
  const Image a = renderer.renderMesh(sphere, view);
  EXPECT_EQ(compareImages(a, renderer.renderMesh(sphere, view)).maxAbs, 0);
  view.waterColor = {0.20f, 0.45f, 0.70f};
  const ImageDiff diff = compareImages(a, renderer.renderMesh(sphere, view), 8);
  EXPECT_GT(static_cast<double>(diff.differingPixels), 0.01 * view.width * view.height);
}

}  // namespace
}  // namespace sluice::render
