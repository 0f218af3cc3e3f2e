// Obstacles of every shape in rendered frames (View::shapes): each appears with its own colour
// where it is, a box at its pose (rotated), and in 3D frames they cast shadows on the floor. 2D
// frames draw them as filled shapes over the water discs. Colours are compared as linear-RGB
// chromaticity (independent of how brightly a face is lit) in 3D, and as exact sRGB values
// (within 2 levels of 255 for MSAA resolve rounding) in the flat 2D frames.
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "render/gl/renderer.h"
#include "render_test_util.h"

namespace {

using namespace sluice::render;
using test::chromaticity;
using test::floorView;
using test::linearOf;

SolidShape shape(SolidShape::Kind kind, Eigen::Vector3f centre, Eigen::Vector3f half,
                 Eigen::Vector3f color) {
  SolidShape s;
  s.kind = kind;
  s.centre = centre;
  s.halfExtents = half;
  s.color = color;
  return s;
}

float luma(const std::uint8_t* p) {
  return linearOf(p).sum();
}

const std::uint8_t* at(const Image& image, const View& view, const Eigen::Vector3f& p) {
  const Eigen::Vector2f q = test::project(view, p);
  return image.pixel(static_cast<int>(q.x()), static_cast<int>(q.y()));
}

TEST(RenderObstacles, SphereCylinderAndRotatedBoxHaveTheirColours3D) {
  View view = floorView();
  const Eigen::Vector3f red(0.8f, 0.08f, 0.05f), green(0.05f, 0.7f, 0.08f), blue(0.05f, 0.1f, 0.8f);
  view.shapes.push_back(
      shape(SolidShape::Kind::Sphere, {-0.5f, 0.3f, 0.0f}, {0.2f, 0.2f, 0.2f}, red));
  // A vertical cylinder: body z along world y.
  SolidShape cyl =
      shape(SolidShape::Kind::Cylinder, {0.5f, 0.25f, 0.0f}, {0.15f, 0.15f, 0.25f}, green);
  cyl.rotation =
      Eigen::Quaternionf::FromTwoVectors(Eigen::Vector3f::UnitZ(), Eigen::Vector3f::UnitY())
          .toRotationMatrix();
  view.shapes.push_back(cyl);
  // A flap-like slab turned 30 degrees about z.
  SolidShape slab = shape(SolidShape::Kind::Box, {0.0f, 0.3f, 0.55f}, {0.05f, 0.3f, 0.2f}, blue);
  slab.rotation = Eigen::AngleAxisf(0.5236f, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  view.shapes.push_back(slab);
  Renderer renderer(view.width, view.height);
  const Image image = renderer.renderMesh(Mesh{}, view);

  const Eigen::Vector3f sphereTop = chromaticity(linearOf(at(image, view, {-0.5f, 0.5f, 0.0f})));
  EXPECT_GT(sphereTop.x(), 0.7f) << sphereTop.transpose();
  const Eigen::Vector3f cylTop = chromaticity(linearOf(at(image, view, {0.5f, 0.5f, 0.0f})));
  EXPECT_GT(cylTop.y(), 0.7f) << cylTop.transpose();
  // The slab's top face centre after the rotation: (0, 0.3, 0.55) + R (0, 0.3, 0).
  const Eigen::Vector3f slabTop = slab.centre + slab.rotation * Eigen::Vector3f(0.0f, 0.3f, 0.0f);
  const Eigen::Vector3f c = chromaticity(linearOf(at(image, view, slabTop)));
  EXPECT_GT(c.z(), 0.7f) << c.transpose();
  // Where the unrotated slab's top would be, at x = 0.1 beyond the turned top: not blue.
  const Eigen::Vector3f off = chromaticity(linearOf(at(image, view, {0.1f, 0.6f, 0.55f})));
  EXPECT_LT(off.z(), 0.6f) << off.transpose();

  // Shadows: the floor under the sphere (the light shines straight down) is darker than the
  // same floor with no obstacles. The sphere hides the floor point below its centre from this
  // camera, so look just in front of the sphere's foot but inside its shadow disc.
  View none = view;
  none.shapes.clear();
  const Image bare = renderer.renderMesh(Mesh{}, none);
  const Eigen::Vector3f shadowed(-0.5f, 0.0f, 0.17f);
  EXPECT_LT(luma(at(image, view, shadowed)), 0.3f * luma(at(bare, none, shadowed)));
  // Outside the shadow the floor is unchanged.
  const Eigen::Vector3f lit(-0.8f, 0.0f, 0.5f);
  EXPECT_NEAR(luma(at(image, view, lit)), luma(at(bare, none, lit)), 0.02f);
}

TEST(RenderObstacles, FlatShapesIn2DFrames) {
  View view;
  view.width = 200;
  view.height = 160;
  view.camera.position = {0.5f, 0.4f, 1.6f};
  view.camera.target = {0.5f, 0.4f, 0.0f};
  view.containerMin = {0.0f, 0.0f, 0.0f};
  view.containerMax = {1.0f, 0.8f, 0.0f};
  const Eigen::Vector3f orange(0.9f, 0.4f, 0.05f), purple(0.4f, 0.05f, 0.6f);
  SolidShape slab = shape(SolidShape::Kind::Box, {0.3f, 0.3f, 0.0f}, {0.03f, 0.2f, 0.01f}, orange);
  slab.rotation = Eigen::AngleAxisf(-0.3f, Eigen::Vector3f::UnitZ()).toRotationMatrix();
  view.shapes.push_back(slab);
  view.shapes.push_back(
      shape(SolidShape::Kind::Sphere, {0.7f, 0.2f, 0.0f}, {0.1f, 0.1f, 0.1f}, purple));
  // Water discs everywhere along the floor, under the shapes too: the shapes are drawn over them.
  std::vector<Eigen::Vector3f> water;
  for (float x = 0.01f; x < 1.0f; x += 0.02f)
    for (float y = 0.01f; y < 0.4f; y += 0.02f)
      water.push_back({x, y, 0.0f});
  Renderer renderer(view.width, view.height);
  const Image image = renderer.renderDiscs(water, 0.015f, view);
  auto expectColour = [&](const Eigen::Vector3f& p, const Eigen::Vector3f& linear) {
    const std::uint8_t* px = at(image, view, p);
    for (int c = 0; c < 3; ++c) {
      const int want = static_cast<int>(std::lround(255.0f * test::encodeSrgb(linear[c])));
      EXPECT_NEAR(px[c], want, 2) << "channel " << c << " at " << p.transpose();
    }
  };
  expectColour({0.7f, 0.2f, 0.0f}, purple);
  expectColour({0.7f, 0.28f, 0.0f}, purple);
  expectColour({0.3f, 0.3f, 0.0f}, orange);
  // Along the slab's turned long axis, 0.15 m from its centre.
  const Eigen::Vector3f along = slab.centre + slab.rotation * Eigen::Vector3f(0.0f, 0.15f, 0.0f);
  expectColour(along, orange);
  // Outside the disc (0.13 m from its centre) the water shows: not purple.
  const std::uint8_t* outside = at(image, view, {0.83f, 0.2f, 0.0f});
  const int purpleBlue = static_cast<int>(std::lround(255.0f * test::encodeSrgb(purple.z())));
  const int purpleRed = static_cast<int>(std::lround(255.0f * test::encodeSrgb(purple.x())));
  EXPECT_TRUE(std::abs(outside[0] - purpleRed) > 10 || std::abs(outside[2] - purpleBlue) > 10);
}

}  // namespace
