// The 3D look with known answers: Beer-Lambert absorption through a slab of known thickness,
// screen-space refraction, the shadow map and its PCF penumbra, wall styles, obstacles, MSAA,
// and byte-identical repeats with every effect on.

#include <gtest/gtest.h>

#include <cmath>

#include "common/errors.h"
#include "render/gl/renderer.h"
#include "render_test_util.h"

namespace sluice::render {
namespace {

using test::expectedSky;
using test::floorView;
using test::linearOf;
using test::maxChannelDifference;

/// Axis-aligned box mesh, counter-clockwise outward, no normals.
Mesh boxMesh(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Mesh m;
  const auto quad = [&m](const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                         const Eigen::Vector3f& c, const Eigen::Vector3f& d) {
    const auto s = static_cast<std::uint32_t>(m.vertices.size());
    m.vertices.insert(m.vertices.end(), {a, b, c, d});
    m.triangles.push_back({s, s + 1, s + 2});
    m.triangles.push_back({s, s + 2, s + 3});
  };
  Eigen::Vector3f p[8];
  for (int i = 0; i < 8; ++i)
    p[i] = {i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z()};
  quad(p[0], p[2], p[3], p[1]);
  quad(p[4], p[5], p[7], p[6]);
  quad(p[0], p[4], p[6], p[2]);
  quad(p[1], p[3], p[7], p[5]);
  quad(p[0], p[1], p[5], p[4]);
  quad(p[2], p[6], p[7], p[3]);
  return m;
}

float luma(const std::uint8_t* p) {
  return linearOf(p).sum();
}

/// Camera on +z looking head-on at a slab [-0.5, 0.5]^2 x [-d/2, d/2]; no container.
View slabView() {
  View view;
  view.width = 160;
  view.height = 120;
  view.camera.position = {0.0f, 0.0f, 3.0f};
  view.camera.target = {0.0f, 0.0f, 0.0f};
  view.camera.fovYDegrees = 45.0f;
  view.drawContainer = false;
  view.waterColor = {0.0f, 0.0f, 0.0f};  // no in-scattering: what is seen is transmitted
  view.light.intensity = 0.0f;           // no diffuse, no highlight
  view.look.refraction = 0.0f;
  view.look.shadows = false;
  return view;
}

TEST(RenderEffects, BeerLambertThroughASlabOfKnownThickness) {
  // Head-on at the image centre: N = V, so Fresnel F = F0 = ((n - 1) / (n + 1))^2 and the
  // reflected ray is horizontal (sky = horizon colour). The pixel must be
  //   (1 - F) * sky(row) * exp(-sigma d) + F * horizon,   sigma = -ln(absorptionColor) / dist,
  // i.e. the transmitted colour is absorptionColor^(d / dist); checked within 2 levels for
  // d = dist / 2, dist and 2 dist.
  View view = slabView();
  Renderer renderer(view.width, view.height);
  const float f0 = std::pow((1.33f - 1.0f) / (1.33f + 1.0f), 2.0f);
  const int cx = view.width / 2, cy = view.height / 2;
  const float t = (view.height - cy - 0.5f) / view.height;
  for (float ratio : {0.5f, 1.0f, 2.0f}) {
    const float d = ratio * view.look.absorptionDistance;
    const Image image =
        renderer.renderMesh(boxMesh({-0.5f, -0.5f, -0.5f * d}, {0.5f, 0.5f, 0.5f * d}), view);
    const std::uint8_t* got = image.pixel(cx, cy);
    for (int c = 0; c < 3; ++c) {
      const float sky = (1.0f - t) * view.skyHorizonColor[c] + t * view.skyZenithColor[c];
      const float transmitted = std::pow(view.look.absorptionColor[c], ratio);
      const float linear = (1.0f - f0) * sky * transmitted + f0 * view.skyHorizonColor[c];
      const int want = static_cast<int>(std::lround(255.0f * test::encodeSrgb(linear)));
      EXPECT_NEAR(got[c], want, 2) << "channel " << c << " at d = " << d;
    }
  }
}

TEST(RenderEffects, AbsorptionOffGivesOpaqueWater) {
  View view = slabView();
  view.look.absorption = false;
  Renderer renderer(view.width, view.height);
  const Image image =
      renderer.renderMesh(boxMesh({-0.5f, -0.5f, -0.05f}, {0.5f, 0.5f, 0.05f}), view);
  // Black water, no light: only the 2 % Fresnel reflection of the horizon remains.
  const float f0 = std::pow(0.33f / 2.33f, 2.0f);
  const std::uint8_t* got = image.pixel(view.width / 2, view.height / 2);
  for (int c = 0; c < 3; ++c) {
    const int want =
        static_cast<int>(std::lround(255.0f * test::encodeSrgb(f0 * view.skyHorizonColor[c])));
    EXPECT_NEAR(got[c], want, 2) << c;
  }
}

Mesh floatingSphere() {
  return test::uvSphere({0.0f, 0.5f, 0.0f}, 0.25f, 64, 32);
}

TEST(RenderEffects, WaterShadowIsBeerLambertAttenuatedLight) {
  // Straight down through the sphere's centre the light crosses 2r = 0.5 m of water, so the
  // floor under it gets T = absorptionColor^(0.5 / absorptionDistance) of the direct light:
  // shadowed / unshadowed = (a + T) / (a + 1) per channel, a the ambient 0.25 x mid-sky. Away
  // from the shadow the floor does not change.
  View view = floorView();
  Renderer renderer(view.width, view.height);
  View off = view;
  off.look.shadows = false;
  const Image lit = renderer.renderMesh(floatingSphere(), off);
  const Image shadowed = renderer.renderMesh(floatingSphere(), view);
  const Eigen::Vector2f under = test::project(view, {0.0f, 0.0f, 0.0f});
  const Eigen::Vector3f s = linearOf(shadowed.pixel(int(under.x()), int(under.y())));
  const Eigen::Vector3f l = linearOf(lit.pixel(int(under.x()), int(under.y())));
  for (int c = 0; c < 3; ++c) {
    const float a = 0.25f * 0.5f * (view.skyHorizonColor[c] + view.skyZenithColor[c]);
    const float t = std::pow(view.look.absorptionColor[c], 0.5f / view.look.absorptionDistance);
    EXPECT_NEAR(s[c] / l[c], (a + t) / (a + 1.0f), 0.04f) << "channel " << c;
  }
  for (const Eigen::Vector3f& p : {Eigen::Vector3f(0.7f, 0.0f, 0.0f), {-0.6f, 0.0f, 0.5f}}) {
    const Eigen::Vector2f q = test::project(view, p);
    EXPECT_LE(maxChannelDifference(
                  shadowed.pixel(int(q.x()), int(q.y())),
                  {lit.pixel(int(q.x()), int(q.y()))[0], lit.pixel(int(q.x()), int(q.y()))[1],
                   lit.pixel(int(q.x()), int(q.y()))[2]}),
              1)
        << "floor away from the shadow changed at " << p.transpose();
  }
}

TEST(RenderEffects, PcfWidensThePenumbra) {
  // Pixels whose light is partly blocked (between 30 % and 90 % of the unshadowed value): a
  // (2r + 1)^2 kernel over a coarse map spreads the edge over several texels.
  View view = floorView();
  view.look.shadowMapSize = 256;
  view.obstacles.push_back({{-0.3f, 0.5f, -0.3f}, {0.3f, 0.6f, 0.3f}, {0.5f, 0.5f, 0.5f}});
  Renderer renderer(view.width, view.height);
  View off = view;
  off.look.shadows = false;
  const Image lit = renderer.renderMesh(Mesh{}, off);
  const auto penumbra = [&](int radius) {
    View v = view;
    v.look.pcfRadius = radius;
    const Image s = renderer.renderMesh(Mesh{}, v);
    int count = 0;
    for (int y = 0; y < s.height; ++y) {
      for (int x = 0; x < s.width; ++x) {
        const float ratio = luma(s.pixel(x, y)) / std::max(luma(lit.pixel(x, y)), 1e-4f);
        if (ratio > 0.3f && ratio < 0.9f) ++count;
      }
    }
    return count;
  };
  const int hard = penumbra(0);
  const int soft = penumbra(3);
  EXPECT_GT(soft, 2 * hard) << "hard " << hard << ", soft " << soft;
}

TEST(RenderEffects, RefractionDisplacesOnlyWhatIsSeenThroughTheWater) {
  View view = floorView();
  view.look.shadows = false;
  Renderer renderer(view.width, view.height);
  View straight = view;
  straight.look.refraction = 0.0f;
  view.look.refraction = 0.08f;
  const Image a = renderer.renderMesh(floatingSphere(), straight);
  const Image b = renderer.renderMesh(floatingSphere(), view);
  // Inside the sphere's disc the checker behind it moves; outside, nothing changes.
  const Eigen::Vector2f c = test::project(view, {0.0f, 0.5f, 0.0f});
  double inside = 0.0;
  int n = 0;
  for (int dy = -8; dy <= 8; ++dy) {
    for (int dx = -8; dx <= 8; ++dx) {
      const std::uint8_t* p = a.pixel(int(c.x()) + dx, int(c.y()) + dy);
      const std::uint8_t* q = b.pixel(int(c.x()) + dx, int(c.y()) + dy);
      for (int k = 0; k < 3; ++k)
        inside += std::abs(p[k] - q[k]);
      n += 3;
    }
  }
  EXPECT_GT(inside / n, 1.0) << "refraction changed nothing inside the sphere";
  for (const auto& [x, y] : {std::pair{2, 2}, {view.width - 3, view.height - 3}, {5, 100}}) {
    for (int k = 0; k < 3; ++k)
      EXPECT_EQ(a.pixel(x, y)[k], b.pixel(x, y)[k]) << x << "," << y;
  }
}

TEST(RenderEffects, WallStyles) {
  View view;
  view.width = 240;
  view.height = 160;
  view.camera.position = {0.0f, 0.8f, 3.0f};
  view.camera.target = {0.0f, 0.4f, 0.0f};
  view.containerMin = {-1.0f, 0.0f, -1.0f};
  view.containerMax = {1.0f, 1.0f, 1.0f};
  view.look.shadows = false;
  Renderer renderer(view.width, view.height);
  const Eigen::Vector2f backWall = test::project(view, {0.0f, 0.8f, -1.0f});
  const Eigen::Vector2f frontEdge = test::project(view, {0.3f, 1.0f, 1.0f});
  const auto at = [](const Image& im, const Eigen::Vector2f& p) {
    return im.pixel(int(p.x()), int(p.y()));
  };
  view.walls = WallStyle::Glass;
  const Image glass = renderer.renderMesh(Mesh{}, view);
  view.walls = WallStyle::CutAway;
  const Image cut = renderer.renderMesh(Mesh{}, view);
  view.walls = WallStyle::Hidden;
  const Image hidden = renderer.renderMesh(Mesh{}, view);
  const int by = int(backWall.y()), fy = int(frontEdge.y());
  // Glass: faint (within 12 levels of the sky), its top front edge a dark line.
  EXPECT_LE(maxChannelDifference(at(glass, backWall), expectedSky(view, by)), 12);
  EXPECT_GT(maxChannelDifference(at(glass, frontEdge), expectedSky(view, fy)), 40);
  // Cut-away: the far wall is an opaque grey panel (chromaticity spread < 0.1); the near walls and
  // their edges are gone.
  EXPECT_GT(maxChannelDifference(at(cut, backWall), expectedSky(view, by)), 20);
  const Eigen::Vector3f grey = test::chromaticity(linearOf(at(cut, backWall)));
  EXPECT_LT(grey.maxCoeff() - grey.minCoeff(), 0.1f);  // grey, tinted by the sky ambient
  EXPECT_LE(maxChannelDifference(at(cut, frontEdge), expectedSky(view, fy)), 1);
  // Hidden: sky wherever no floor is.
  EXPECT_LE(maxChannelDifference(at(hidden, backWall), expectedSky(view, by)), 1);
  EXPECT_LE(maxChannelDifference(at(hidden, frontEdge), expectedSky(view, fy)), 1);
}

TEST(RenderEffects, ObstaclesHaveTheirOwnColourAndCastShadows) {
  View view = floorView();
  view.obstacles.push_back({{-0.2f, 0.3f, -0.2f}, {0.2f, 0.5f, 0.2f}, {0.8f, 0.1f, 0.05f}});
  Renderer renderer(view.width, view.height);
  const Image image = renderer.renderMesh(Mesh{}, view);
  const Eigen::Vector2f top = test::project(view, {0.0f, 0.5f, 0.0f});
  const Eigen::Vector3f c = test::chromaticity(linearOf(image.pixel(int(top.x()), int(top.y()))));
  EXPECT_GT(c.x(), 0.7f) << "obstacle top is not red: " << c.transpose();
  View noBox = view;
  noBox.obstacles.clear();
  const Image floorOnly = renderer.renderMesh(Mesh{}, noBox);
  // Under the box's front edge, on the floor in view: shadowed.
  const Eigen::Vector2f under = test::project(view, {0.0f, 0.0f, 0.18f});
  EXPECT_LT(luma(image.pixel(int(under.x()), int(under.y()))),
            0.3f * luma(floorOnly.pixel(int(under.x()), int(under.y()))));
}

TEST(RenderEffects, MultisamplingSmoothsEdges) {
  // A dark triangle over the sky: without anti-aliasing every pixel is either water or sky;
  // with 4x samples the edge pixels take intermediate values.
  View view = slabView();
  view.look.absorption = false;
  Mesh tri;
  tri.vertices = {{-0.9f, -0.7f, 0.0f}, {0.8f, -0.5f, 0.0f}, {0.1f, 0.9f, 0.0f}};
  tri.triangles = {{0, 1, 2}};
  Renderer renderer(view.width, view.height);
  const auto intermediate = [&](int samples) {
    View v = view;
    v.antialias = samples > 1 ? AntiAlias::Msaa : AntiAlias::None;
    v.samples = samples;
    const Image im = renderer.renderMesh(tri, v);
    int count = 0;
    for (int y = 0; y < im.height; ++y) {
      for (int x = 0; x < im.width; ++x) {
        const float sky = [&] {
          const auto s = expectedSky(v, y);
          return test::decodeSrgb(s[0]) + test::decodeSrgb(s[1]) + test::decodeSrgb(s[2]);
        }();
        const float l = luma(im.pixel(x, y)) / sky;
        if (l > 0.2f && l < 0.8f) ++count;
      }
    }
    return count;
  };
  EXPECT_EQ(intermediate(1), 0);
  EXPECT_GT(intermediate(4), 100);
}

TEST(RenderEffects, EveryEffectOnRepeatsByteForByte) {
  View view = floorView();
  view.walls = WallStyle::CutAway;
  view.obstacles.push_back({{0.4f, 0.0f, -0.6f}, {0.7f, 0.3f, -0.3f}, {0.3f, 0.6f, 0.2f}});
  Renderer renderer(view.width, view.height);
  const Image a = renderer.renderMesh(floatingSphere(), view);
  View other = view;
  other.samples = 1;
  other.width = 100;
  other.look.shadowMapSize = 512;
  (void)renderer.renderMesh(floatingSphere(), other);
  const Image b = renderer.renderMesh(floatingSphere(), view);
  EXPECT_TRUE(a.rgb == b.rgb);
  Renderer second(view.width, view.height);
  EXPECT_TRUE(second.renderMesh(floatingSphere(), view).rgb == a.rgb);
}

TEST(RenderEffects, SkippingEmptyTrianglesLeavesTheFrameUnchanged) {
  // A sphere of 51,200 triangles, far finer than the pixels and the shadow-map texels: most
  // triangles cover no sample and are not sent to the GL (View::skipEmptyTriangles). The frame
  // must be the same byte for byte as with every triangle sent, for FXAA, no anti-aliasing and
  // MSAA (where only the shadow passes skip), every effect on, and for a close camera whose
  // near plane cuts the sphere.
  const Mesh fine = test::uvSphere({0.0f, 0.5f, 0.0f}, 0.25f, 320, 160);
  View base = floorView();
  base.walls = WallStyle::Glass;
  base.light.direction = {-0.4f, -1.0f, -0.3f};
  base.obstacles.push_back({{0.4f, 0.0f, -0.6f}, {0.7f, 0.3f, -0.3f}, {0.3f, 0.6f, 0.2f}});
  Renderer renderer(base.width, base.height);
  View close = base;
  close.camera.position = {0.1f, 0.62f, 0.26f};
  close.camera.target = {0.0f, 0.5f, 0.0f};
  for (const View& start : {base, close}) {
    for (AntiAlias aa : {AntiAlias::Fxaa, AntiAlias::None, AntiAlias::Msaa}) {
      View view = start;
      view.antialias = aa;
      View every = view;
      every.skipEmptyTriangles = false;
      const Image skipped = renderer.renderMesh(fine, view);
      const Image all = renderer.renderMesh(fine, every);
      int worst = 0;
      for (std::size_t i = 0; i < skipped.rgb.size(); ++i)
        worst = std::max(worst, std::abs(skipped.rgb[i] - all.rgb[i]));
      EXPECT_EQ(worst, 0) << "antialias " << static_cast<int>(aa) << ", camera at "
                          << view.camera.position.transpose();
    }
  }
}

TEST(RenderEffects, BadLookThrows) {
  View view = floorView();
  Renderer renderer(64, 64);
  View v = view;
  v.look.absorptionColor.x() = 0.0f;
  EXPECT_THROW(renderer.renderMesh(Mesh{}, v), InputError);
  v = view;
  v.look.shadowMapSize = 10;
  EXPECT_THROW(renderer.renderMesh(Mesh{}, v), InputError);
  v = view;
  v.samples = 0;
  EXPECT_THROW(renderer.renderMesh(Mesh{}, v), InputError);
}

}  // namespace
}  // namespace sluice::render
