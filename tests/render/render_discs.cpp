// 2D scenes: a grid of discs seen from the front inside the drawn container.

#include <gtest/gtest.h>

#include <vector>

#include "common/errors.h"
#include "render/gl/renderer.h"
#include "render_test_util.h"

namespace sluice::render {
namespace {

using test::chromaticity;
using test::expectedSky;
using test::linearOf;
using test::maxChannelDifference;

/// The dam_break_2d framing: tank 1 m x 0.6 m, camera on +z looking along -z.
View tankView() {
  View view;
  view.width = 640;
  view.height = 400;
  view.camera.position = {0.5f, 0.3f, 1.6f};
  view.camera.target = {0.5f, 0.3f, 0.0f};
  view.camera.fovYDegrees = 40.0f;
  view.containerMin = {0.0f, 0.0f, 0.0f};
  view.containerMax = {1.0f, 0.6f, 0.0f};
  return view;
}

/// 10 x 10 discs with centres 0.02 m apart in the lower-left of the tank, radius 0.008 m
/// (about 3 px on screen) so the gaps between them show.
std::vector<Eigen::Vector3f> grid() {
  std::vector<Eigen::Vector3f> centres;
  for (int j = 0; j < 10; ++j) {
    for (int i = 0; i < 10; ++i)
      centres.emplace_back(0.05f + 0.02f * i, 0.05f + 0.02f * j, 0.0f);
  }
  return centres;
}

constexpr float kRadius = 0.008f;

std::array<int, 3> at(const Image& image, const View& view, const Eigen::Vector3f& p) {
  const Eigen::Vector2f px = test::project(view, p);
  const std::uint8_t* v = image.pixel(int(px.x()), int(px.y()));
  return {v[0], v[1], v[2]};
}

TEST(RenderDiscs, DiscCentresAreWaterAndBackgroundIsNot) {
  const View view = tankView();
  Renderer renderer(view.width, view.height);
  const Image image = renderer.renderDiscs(grid(), kRadius, view);
  const Eigen::Vector3f want = chromaticity(view.waterColor);
  for (const Eigen::Vector3f& c : grid()) {
    const Eigen::Vector2f px = test::project(view, c);
    const std::uint8_t* v = image.pixel(int(px.x()), int(px.y()));
    // Discs are water coloured times a depth factor in [0.7, 1]: chromaticity within 0.02.
    ASSERT_LT((chromaticity(linearOf(v)) - want).cwiseAbs().maxCoeff(), 0.02f)
        << "disc at " << c.transpose();
  }
  // Between four discs (a gap of 0.004 m, about 1.6 px, at the diagonal midpoint) and far from
  // them: the light container back panel, which is grey, not blue.
  for (const Eigen::Vector3f& p : {Eigen::Vector3f(0.8f, 0.45f, 0.0f),
                                   Eigen::Vector3f(0.06f + 0.02f * 4, 0.06f + 0.02f * 4, 0)}) {
    const Eigen::Vector3f panel = chromaticity(
        linearOf(image.pixel(int(test::project(view, p).x()), int(test::project(view, p).y()))));
    EXPECT_LT(panel.maxCoeff() - panel.minCoeff(), 0.03f) << "at " << p.transpose();
  }
  // Above the tank: sky, to within rounding.
  const Eigen::Vector2f above = test::project(view, {0.5f, 0.75f, 0.0f});
  EXPECT_LE(maxChannelDifference(image.pixel(int(above.x()), int(above.y())),
                                 expectedSky(view, int(above.y()))),
            1);
}

TEST(RenderDiscs, ContainerFloorAndWallsAreDrawnOutsideTheTank) {
  const View view = tankView();
  Renderer renderer(view.width, view.height);
  const Image image = renderer.renderDiscs(grid(), kRadius, view);
  // Wall bands are max(1.5 % of the larger tank side, radius) = 0.015 m thick, just outside the
  // tank: sample at half their thickness. They are dark grey (linear 0.18-0.21 -> sRGB < 130).
  for (const Eigen::Vector3f& p :
       {Eigen::Vector3f(0.5f, -0.0075f, 0.0f), Eigen::Vector3f(-0.0075f, 0.3f, 0.0f),
        Eigen::Vector3f(1.0075f, 0.3f, 0.0f)}) {
    const auto v = at(image, view, p);
    EXPECT_LT(std::max({v[0], v[1], v[2]}), 130) << "wall at " << p.transpose();
    EXPECT_LE(std::max({v[0], v[1], v[2]}) - std::min({v[0], v[1], v[2]}), 8);
  }
  // Below the floor band and beside the walls, outside the tank: sky again.
  for (const Eigen::Vector3f& p :
       {Eigen::Vector3f(0.5f, -0.05f, 0.0f), Eigen::Vector3f(-0.05f, 0.3f, 0.0f)}) {
    const Eigen::Vector2f px = test::project(view, p);
    EXPECT_LE(
        maxChannelDifference(image.pixel(int(px.x()), int(px.y())), expectedSky(view, int(px.y()))),
        1)
        << p.transpose();
  }
  // Without the container the panel is gone: an empty tank point shows sky.
  View bare = view;
  bare.drawContainer = false;
  const Image open = renderer.renderDiscs(grid(), kRadius, bare);
  const Eigen::Vector2f px = test::project(view, {0.8f, 0.45f, 0.0f});
  EXPECT_LE(
      maxChannelDifference(open.pixel(int(px.x()), int(px.y())), expectedSky(view, int(px.y()))),
      1);
}

TEST(RenderDiscs, DeeperWaterIsDarker) {
  // Two discs at the floor and near the top of the tank: the depth factor (0.7 at the floor to
  // 1 at the top) makes the lower one darker by about that ratio in linear light.
  const View view = tankView();
  Renderer renderer(view.width, view.height);
  const std::vector<Eigen::Vector3f> two = {{0.3f, 0.0f + 0.02f, 0.0f}, {0.7f, 0.58f, 0.0f}};
  const Image image = renderer.renderDiscs(two, 0.015f, view);
  const auto linearAt = [&](const Eigen::Vector3f& p) {
    const Eigen::Vector2f px = test::project(view, p);
    return linearOf(image.pixel(int(px.x()), int(px.y())));
  };
  const float ratio = linearAt(two[0]).sum() / linearAt(two[1]).sum();
  EXPECT_NEAR(ratio, (0.7f + 0.3f * 0.02f / 0.6f) / (0.7f + 0.3f * 0.58f / 0.6f), 0.03f);
}

TEST(RenderDiscs, RepeatableAndManyDiscsAreFine) {
  const View view = tankView();
  Renderer renderer(view.width, view.height);
  std::vector<Eigen::Vector3f> many;
  for (int j = 0; j < 200; ++j) {
    for (int i = 0; i < 250; ++i)
      many.emplace_back(0.002f * i, 0.0025f * j, 0.0f);
  }
  const Image a = renderer.renderDiscs(many, 0.0015f, view);
  const Image b = renderer.renderDiscs(many, 0.0015f, view);
  EXPECT_TRUE(a.rgb == b.rgb);
  Renderer other(view.width, view.height);
  EXPECT_TRUE(other.renderDiscs(many, 0.0015f, view).rgb == a.rgb);
  // The dense block covers the lower left: its middle is water.
  const auto v = at(a, view, {0.25f, 0.25f, 0.0f});
  EXPECT_GT(v[2], v[0] + 40);
}

TEST(RenderDiscs, EmptyAndInvalid) {
  const View view = tankView();
  Renderer renderer(view.width, view.height);
  const Image empty = renderer.renderDiscs({}, kRadius, view);
  EXPECT_EQ(empty.width, view.width);
  EXPECT_THROW(renderer.renderDiscs(grid(), 0.0f, view), InputError);
  EXPECT_THROW(renderer.renderDiscs(grid(), -1.0f, view), InputError);
}

}  // namespace
}  // namespace sluice::render
