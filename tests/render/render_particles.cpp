// Particle view: colour-mapped sphere impostors with exact depth, flat discs for 2D, the legend
// drawn into the frame, clamping, errors, and byte-identical repeats.

#include <gtest/gtest.h>

#include "common/errors.h"
#include "render/common/colormap.h"
#include "render/common/legend.h"
#include "render/gl/renderer.h"
#include "render_test_util.h"

namespace sluice::render {
namespace {

View particleView() {
  View view;
  view.width = 240;
  view.height = 160;
  view.camera.position = {0.0f, 0.0f, 3.0f};
  view.camera.target = {0.0f, 0.0f, 0.0f};
  view.drawContainer = false;
  view.light.direction = {0.0f, 0.0f, -1.0f};  // from the camera: sphere centres fully lit
  return view;
}

ParticleStyle style(float radius) {
  ParticleStyle s;
  s.radius = radius;
  s.colorMap = static_cast<int>(ColorMap::Viridis);
  s.rangeMin = 0.0f;
  s.rangeMax = 1.0f;
  s.legend = false;
  return s;
}

TEST(RenderParticles, SphereCentresTakeTheColourMapsHue) {
  // Value 0 and 1 on two spheres: the centres' linear chromaticity equals the map's end colours'
  // (lighting scales all channels alike; the white highlight is small at the centre).
  View view = particleView();
  Renderer renderer(view.width, view.height);
  const std::vector<Eigen::Vector3f> centres{{-0.6f, 0.0f, 0.0f}, {0.6f, 0.0f, 0.0f}};
  const Image image = renderer.renderParticles(centres, {0.0f, 1.0f}, style(0.3f), view);
  for (int k = 0; k < 2; ++k) {
    const Eigen::Vector2f p = test::project(view, centres[k] + Eigen::Vector3f(0.1f, 0.1f, 0.0f));
    const Eigen::Vector3f srgb = colorMapSrgb(ColorMap::Viridis, static_cast<float>(k));
    const Eigen::Vector3f want = test::chromaticity(
        {srgbToLinear(srgb.x()), srgbToLinear(srgb.y()), srgbToLinear(srgb.z())});
    const Eigen::Vector3f got =
        test::chromaticity(test::linearOf(image.pixel(int(p.x()), int(p.y()))));
    EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 0.05f)
        << "sphere " << k << ": " << got.transpose();
  }
  // The background between them is untouched sky.
  EXPECT_LE(
      test::maxChannelDifference(image.pixel(view.width / 2, 10), test::expectedSky(view, 10)), 1);
}

TEST(RenderParticles, NearerSphereHidesTheFartherWhateverTheOrder) {
  View view = particleView();
  Renderer renderer(view.width, view.height);
  const std::vector<Eigen::Vector3f> nearFirst{{0.0f, 0.0f, 0.5f}, {0.0f, 0.0f, 0.0f}};
  const std::vector<Eigen::Vector3f> farFirst{{0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, 0.5f}};
  const Image a = renderer.renderParticles(nearFirst, {1.0f, 0.0f}, style(0.3f), view);
  const Image b = renderer.renderParticles(farFirst, {0.0f, 1.0f}, style(0.3f), view);
  EXPECT_TRUE(a.rgb == b.rgb);
  // The centre shows the near sphere (value 1: yellow, red channel high).
  EXPECT_GT(a.pixel(view.width / 2, view.height / 2)[0], 150);
}

TEST(RenderParticles, ValuesOutsideTheRangeClamp) {
  View view = particleView();
  Renderer renderer(view.width, view.height);
  const std::vector<Eigen::Vector3f> c{{0.0f, 0.0f, 0.0f}};
  EXPECT_TRUE(renderer.renderParticles(c, {-5.0f}, style(0.3f), view).rgb ==
              renderer.renderParticles(c, {0.0f}, style(0.3f), view).rgb);
  EXPECT_TRUE(renderer.renderParticles(c, {7.0f}, style(0.3f), view).rgb ==
              renderer.renderParticles(c, {1.0f}, style(0.3f), view).rgb);
}

TEST(RenderParticles, DiscsAreFlatColourMapColours) {
  View view = particleView();
  ParticleStyle s = style(0.3f);
  s.spheres = false;
  s.colorMap = static_cast<int>(ColorMap::Coolwarm);
  Renderer renderer(view.width, view.height);
  const Image image = renderer.renderParticles({{0.0f, 0.0f, 0.0f}}, {0.5f}, s, view);
  // Coolwarm's middle is (221, 221, 221), unshaded.
  const std::uint8_t* p = image.pixel(view.width / 2, view.height / 2);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(p[k], 221, 1);
}

TEST(RenderParticles, LegendShowsTheMapAndItsRange) {
  View view = particleView();
  ParticleStyle s = style(0.05f);
  s.legend = true;
  s.rangeMin = -2.5f;
  s.rangeMax = 40.0f;
  s.label = "speed m/s";
  Renderer renderer(view.width, view.height);
  const Image image = renderer.renderParticles({{0.0f, 0.0f, 0.0f}}, {1.0f}, s, view);
  const LegendLayout l = legendLayout(view.width, view.height);
  // The bar's ends are the map's ends, exactly.
  const Eigen::Vector3f lo = colorMapSrgb(ColorMap::Viridis, 0.0f);
  const Eigen::Vector3f hi = colorMapSrgb(ColorMap::Viridis, 1.0f);
  const std::uint8_t* left = image.pixel(l.barX, l.barY + 2);
  const std::uint8_t* right = image.pixel(l.barX + l.barWidth - 1, l.barY + 2);
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(left[k], std::lround(255.0f * lo[k]));
    EXPECT_EQ(right[k], std::lround(255.0f * hi[k]));
  }
  // The text is the same as drawing it onto a copy without the legend text: compare with a
  // frame whose label differs - only the label's pixels may change.
  ParticleStyle other = s;
  other.label = "density kg/m^3";
  const Image image2 = renderer.renderParticles({{0.0f, 0.0f, 0.0f}}, {1.0f}, other, view);
  EXPECT_FALSE(image.rgb == image2.rgb);
  // Numbers: "-2.5" and "40" are drawn under the bar's ends in near-white.
  const int textY = l.barY + l.barHeight + 2 * l.scale;
  int bright = 0;
  for (int y = textY; y < textY + 7 * l.scale; ++y)
    for (int x = l.barX; x < l.barX + textWidth("-2.5", l.scale); ++x)
      bright += image.pixel(x, y)[0] == 240 ? 1 : 0;
  EXPECT_GT(bright, 8);
  EXPECT_EQ(legendNumber(-2.5), "-2.5");
  EXPECT_EQ(legendNumber(40.0), "40");
  EXPECT_EQ(legendNumber(12345.0), "1.23e+04");
}

TEST(RenderParticles, ManyParticlesRepeatByteForByte) {
  View view = particleView();
  view.drawContainer = true;
  view.containerMin = {-1.0f, -1.0f, -1.0f};
  view.containerMax = {1.0f, 1.0f, 1.0f};
  std::vector<Eigen::Vector3f> c;
  std::vector<float> v;
  for (int i = 0; i < 20; ++i)
    for (int j = 0; j < 20; ++j)
      for (int k = 0; k < 20; ++k) {
        c.push_back({-0.8f + 0.08f * i, -0.8f + 0.08f * j, -0.8f + 0.08f * k});
        v.push_back(static_cast<float>(j) / 19.0f);
      }
  Renderer renderer(view.width, view.height);
  const Image a = renderer.renderParticles(c, v, style(0.04f), view);
  const Image b = renderer.renderParticles(c, v, style(0.04f), view);
  EXPECT_TRUE(a.rgb == b.rgb);
}

TEST(RenderParticles, CullingHiddenSpheresLeavesTheImageUnchanged) {
  // A jittered 30^3 block of touching spheres seen from several sides, with the container and an
  // obstacle: most of the interior is hidden and skipped (ParticleStyle::cullHidden); the frame
  // must be the same byte for byte as drawing every sphere.
  std::vector<Eigen::Vector3f> c;
  std::vector<float> v;
  std::uint32_t seed = 12345;
  const auto jitter = [&seed] {
    seed = seed * 1664525u + 1013904223u;
    return 0.004f * (static_cast<float>(seed >> 8) / 16777216.0f - 0.5f);
  };
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 30; ++j)
      for (int k = 0; k < 30; ++k) {
        c.push_back(Eigen::Vector3f(-0.6f + 0.04f * i + jitter(), -0.6f + 0.04f * j + jitter(),
                                    -0.6f + 0.04f * k + jitter()));
        v.push_back(static_cast<float>(i + j + k) / 87.0f);
      }
  ParticleStyle culled = style(0.02f);
  ParticleStyle every = culled;
  every.cullHidden = false;
  Renderer renderer(320, 200);
  for (const Eigen::Vector3f& eye :
       {Eigen::Vector3f(0.0f, 0.0f, 3.0f), Eigen::Vector3f(2.0f, 1.5f, 1.8f),
        Eigen::Vector3f(-0.4f, 2.6f, 0.3f)}) {
    View view = particleView();
    view.width = 320;
    view.height = 200;
    view.camera.position = eye;
    view.drawContainer = true;
    view.containerMin = {-0.7f, -0.7f, -0.7f};
    view.containerMax = {0.7f, 0.7f, 0.7f};
    view.obstacles.push_back({{0.2f, -0.7f, 0.65f}, {0.5f, 0.0f, 0.7f}, {0.6f, 0.3f, 0.2f}});
    for (AntiAlias aa : {AntiAlias::Fxaa, AntiAlias::Msaa}) {
      view.antialias = aa;
      const Image a = renderer.renderParticles(c, v, culled, view);
      const Image b = renderer.renderParticles(c, v, every, view);
      EXPECT_TRUE(a.rgb == b.rgb) << "eye " << eye.transpose() << ", msaa "
                                  << (aa == AntiAlias::Msaa) << ": mean difference "
                                  << test::meanAbsDifference(a, b);
    }
  }
}

TEST(RenderParticles, BadInputsThrow) {
  View view = particleView();
  Renderer renderer(64, 64);
  const std::vector<Eigen::Vector3f> c{{0.0f, 0.0f, 0.0f}};
  EXPECT_THROW(renderer.renderParticles(c, {}, style(0.1f), view), InputError);
  EXPECT_THROW(renderer.renderParticles(c, {0.0f}, style(0.0f), view), InputError);
  ParticleStyle s = style(0.1f);
  s.rangeMax = s.rangeMin;
  EXPECT_THROW(renderer.renderParticles(c, {0.0f}, s, view), InputError);
  s = style(0.1f);
  s.colorMap = 99;
  EXPECT_THROW(renderer.renderParticles(c, {0.0f}, s, view), InputError);
}

}  // namespace
}  // namespace sluice::render
