// Known answers for the renderer's CPU helpers: image metrics (PSNR, SSIM, fraction over a
// threshold, heat map), colour maps, the bitmap font, camera animation and the vorticity
// estimate of the particle view.

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "render/common/camera_path.h"
#include "render/common/colormap.h"
#include "render/common/image_diff.h"
#include "render/common/legend.h"
#include "render/common/particle_fields.h"

namespace sluice::render {
namespace {

Image uniform(int w, int h, int v) {
  Image im(w, h);
  std::fill(im.rgb.begin(), im.rgb.end(), static_cast<std::uint8_t>(v));
  return im;
}

Image noise(int w, int h, unsigned seed) {
  Image im(w, h);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> d(30, 220);
  for (auto& b : im.rgb)
    b = static_cast<std::uint8_t>(d(rng));
  return im;
}

TEST(ImageMetrics, IdenticalImages) {
  const Image a = noise(64, 48, 1);
  const ImageDiff d = compareImages(a, a, 0);
  EXPECT_TRUE(d.sameSize);
  EXPECT_EQ(d.maxAbs, 0);
  EXPECT_EQ(d.differingPixels, 0u);
  EXPECT_TRUE(std::isinf(d.psnr));
  EXPECT_DOUBLE_EQ(d.ssim, 1.0);
}

TEST(ImageMetrics, PsnrOfAUniformOffset) {
  // Every channel off by k: MSE = k^2, PSNR = 20 log10(255 / k).
  const Image a = noise(40, 30, 2);
  for (int k : {1, 5, 20}) {
    Image b = a;
    for (auto& v : b.rgb)
      v = static_cast<std::uint8_t>(v + k);  // noise is in [30, 220]: no overflow
    const ImageDiff d = compareImages(a, b, 3);
    EXPECT_NEAR(d.psnr, 20.0 * std::log10(255.0 / k), 1e-9) << k;
    EXPECT_EQ(d.maxAbs, k);
    EXPECT_DOUBLE_EQ(d.meanAbs, k);
    EXPECT_DOUBLE_EQ(d.fractionOver(), k > 3 ? 1.0 : 0.0);
  }
}

TEST(ImageMetrics, FractionOverThresholdCountsPixelsNotChannels) {
  Image a = uniform(10, 10, 100);
  Image b = a;
  b.pixel(0, 0)[2] = 120;  // one channel of one pixel, 20 over
  b.pixel(5, 5)[0] = 104;  // within a threshold of 4
  const ImageDiff d = compareImages(a, b, 4);
  EXPECT_EQ(d.differingPixels, 1u);
  EXPECT_DOUBLE_EQ(d.fractionOver(), 0.01);
  EXPECT_EQ(d.maxAbs, 20);
}

TEST(ImageMetrics, SsimOfUniformImagesIsTheLuminanceTerm) {
  // Zero variance everywhere: SSIM = (2 mu_a mu_b + C1) / (mu_a^2 + mu_b^2 + C1), C1 = (0.01 L)^2.
  const Image a = uniform(32, 32, 100), b = uniform(32, 32, 140);
  const double c1 = 2.55 * 2.55;
  const double want = (2.0 * 100 * 140 + c1) / (100.0 * 100 + 140.0 * 140 + c1);
  EXPECT_NEAR(compareImages(a, b).ssim, want, 1e-12);
}

TEST(ImageMetrics, SsimOfAContrastInvertedPatternIsNegative) {
  // A checkerboard against its inverse around the same mean: luminance terms 1, structure -1,
  // so SSIM = (C2 - 2 s^2) / (2 s^2 + C2) with s the window's standard deviation, which for
  // levels 100 +- 50 over whole windows is close to 50 (exactly: Gaussian-weighted variance of
  // a +-50 pattern is 2500 minus the squared weighted mean, ~0): about -0.9986.
  Image a(33, 33), b(33, 33);
  for (int y = 0; y < 33; ++y)
    for (int x = 0; x < 33; ++x) {
      const bool on = (x + y) % 2 == 0;
      std::fill_n(a.pixel(x, y), 3, static_cast<std::uint8_t>(on ? 150 : 50));
      std::fill_n(b.pixel(x, y), 3, static_cast<std::uint8_t>(on ? 50 : 150));
    }
  const double ssim = compareImages(a, b).ssim;
  const double c2 = 7.65 * 7.65;
  EXPECT_NEAR(ssim, (c2 - 2 * 2500.0) / (2 * 2500.0 + c2), 2e-3);
  // Small noise keeps SSIM near 1, a different image drops it far.
  const Image n1 = noise(48, 48, 3);
  Image n2 = n1;
  n2.rgb[100] = static_cast<std::uint8_t>(n2.rgb[100] + 3);
  EXPECT_GT(compareImages(n1, n2).ssim, 0.999);
  EXPECT_LT(compareImages(n1, noise(48, 48, 4)).ssim, 0.1);
}

TEST(ImageMetrics, SizeMismatchIsReported) {
  const ImageDiff d = compareImages(uniform(10, 10, 0), uniform(10, 11, 0));
  EXPECT_FALSE(d.sameSize);
}

TEST(ImageMetrics, HeatMapMarksOnlyPixelsOverTheThreshold) {
  Image a = uniform(8, 8, 100);
  Image b = a;
  b.pixel(3, 4)[1] = 255;
  const Image heat = diffHeatMap(a, b, 2);
  for (int y = 0; y < 8; ++y)
    for (int x = 0; x < 8; ++x) {
      const std::uint8_t* p = heat.pixel(x, y);
      if (x == 3 && y == 4) {
        EXPECT_GT(p[0], 200);  // hot
        EXPECT_NE(p[0], p[2]);
      } else {
        EXPECT_EQ(p[0], 30);  // 30 % of the luma 100, grey
        EXPECT_EQ(p[1], 30);
        EXPECT_EQ(p[2], 30);
      }
    }
}

TEST(ColorMaps, EndsAndMiddlesArePublishedValues) {
  const Eigen::Vector3f v0 = colorMapSrgb(ColorMap::Viridis, 0.0f) * 255.0f;
  const Eigen::Vector3f v1 = colorMapSrgb(ColorMap::Viridis, 1.0f) * 255.0f;
  const Eigen::Vector3f vm = colorMapSrgb(ColorMap::Viridis, 0.5f) * 255.0f;
  EXPECT_TRUE(v0.isApprox(Eigen::Vector3f(0x44, 0x01, 0x54)));
  EXPECT_TRUE(v1.isApprox(Eigen::Vector3f(0xfd, 0xe7, 0x25)));
  EXPECT_TRUE(vm.isApprox(Eigen::Vector3f(0x21, 0x91, 0x8c)));
  EXPECT_TRUE(
      (colorMapSrgb(ColorMap::Coolwarm, 0.5f) * 255.0f).isApprox(Eigen::Vector3f::Constant(221)));
  EXPECT_TRUE(colorMapSrgb(ColorMap::Gray, 2.0f).isApprox(Eigen::Vector3f::Ones()));
  EXPECT_TRUE(colorMapSrgb(ColorMap::Viridis, NAN).isApprox(colorMapSrgb(ColorMap::Viridis, 0.0f)));
  EXPECT_EQ(parseColorMap("coolwarm"), ColorMap::Coolwarm);
  EXPECT_FALSE(parseColorMap("jet").has_value());
}

TEST(BitmapFont, DrawsKnownGlyphPixels) {
  Image im = uniform(20, 10, 0);
  drawText(im, 1, 1, "-", 1, {255, 255, 255});
  // '-' is the middle row (row 3) of five pixels.
  for (int x = 0; x < 20; ++x)
    for (int y = 0; y < 10; ++y) {
      const bool on = y == 4 && x >= 1 && x <= 5;
      EXPECT_EQ(im.pixel(x, y)[0], on ? 255 : 0) << x << "," << y;
    }
  EXPECT_EQ(textWidth("1.5e", 2), (6 * 4 - 1) * 2);
  for (char c : std::string("0123456789.-+eE/^()abcdefghijklmnopqrstuvwxyz"))
    EXPECT_TRUE(fontGlyphs().count(c)) << c;
}

TEST(CameraAnimation, OrbitKeysAndInterpolation) {
  Camera base;
  CameraAnimation orbit;
  orbit.mode = CameraAnimation::Mode::Orbit;
  orbit.orbitCentre = {1.0f, 0.0f, 0.0f};
  orbit.orbitRadius = 2.0f;
  orbit.orbitHeight = 0.5f;
  orbit.orbitDegreesPerSecond = 90.0f;
  const Camera c0 = orbit.at(0.0, base), c1 = orbit.at(1.0, base);
  EXPECT_TRUE(c0.position.isApprox(Eigen::Vector3f(1.0f, 0.5f, 2.0f), 1e-6f));
  EXPECT_TRUE(c1.position.isApprox(Eigen::Vector3f(3.0f, 0.5f, 0.0f), 1e-5f));
  EXPECT_TRUE(c1.target.isApprox(orbit.orbitCentre));

  CameraAnimation path;
  path.mode = CameraAnimation::Mode::Path;
  path.keys = {{0.0, {0, 0, 4}, {0, 0, 0}, 40.0f},
               {1.0, {2, 0, 4}, {0, 1, 0}, 60.0f},
               {3.0, {2, 2, 4}, {0, 1, 0}, 30.0f}};
  path.smooth = false;
  const Camera mid = path.at(0.5, base);
  EXPECT_TRUE(mid.position.isApprox(Eigen::Vector3f(1, 0, 4)));
  EXPECT_TRUE(mid.target.isApprox(Eigen::Vector3f(0, 0.5f, 0)));
  EXPECT_FLOAT_EQ(mid.fovYDegrees, 50.0f);
  EXPECT_TRUE(path.at(2.0, base).position.isApprox(Eigen::Vector3f(2, 1, 4)));
  EXPECT_TRUE(path.at(-1.0, base).position.isApprox(Eigen::Vector3f(0, 0, 4)));
  EXPECT_TRUE(path.at(9.0, base).position.isApprox(Eigen::Vector3f(2, 2, 4)));
  path.smooth = true;  // passes through every key, differs from linear between them
  for (const auto& k : path.keys)
    EXPECT_TRUE(path.at(k.time, base).position.isApprox(k.position, 1e-5f)) << k.time;
  EXPECT_FALSE(path.at(0.5, base).position.isApprox(Eigen::Vector3f(1, 0, 4), 1e-3f));
  CameraAnimation fixed;
  EXPECT_TRUE(fixed.at(5.0, base).position.isApprox(base.position));
}

/// A lattice block with velocities of a rigid rotation about z (2D) or about an axis (3D).
void lattice(int dim, int n, double dp, const Eigen::Vector3d& omega,
             std::vector<Eigen::Vector3f>& x, std::vector<Eigen::Vector3f>& v) {
  for (int k = 0; k < (dim == 3 ? n : 1); ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d p(i * dp, j * dp, dim == 3 ? k * dp : 0.0);
        x.push_back(p.cast<float>());
        v.push_back(omega.cross(p - Eigen::Vector3d(0.3, 0.2, 0.1 * (dim == 3))).cast<float>());
      }
}

TEST(ParticleFields, VorticityOfARigidRotationIsTwiceTheAngularVelocity) {
  // curl(omega x r) = 2 omega, everywhere, surface and corners included (the corrected
  // gradient is exact for linear fields): checked to 1e-3 relative on every particle.
  const double dp = 0.02, h = 1.3 * dp, rho = 1000.0;
  {
    std::vector<Eigen::Vector3f> x, v;
    lattice(2, 20, dp, {0.0, 0.0, 1.5}, x, v);
    const auto w = vorticity(x, v, {}, rho * dp * dp, rho, h, 2);
    for (std::size_t i = 0; i < w.size(); ++i)
      ASSERT_NEAR(w[i], 3.0f, 3e-3f) << i;
  }
  {
    std::vector<Eigen::Vector3f> x, v;
    const Eigen::Vector3d omega(0.4, -1.0, 0.8);
    lattice(3, 10, dp, omega, x, v);
    const std::vector<float> rhos(x.size(), static_cast<float>(rho));
    const auto w = vorticity(x, v, rhos, rho * dp * dp * dp, rho, h, 3);
    for (std::size_t i = 0; i < w.size(); ++i)
      ASSERT_NEAR(w[i], 2.0 * omega.norm(), 3e-3) << i;
  }
}

TEST(ParticleFields, UniformFlowAndShearHaveTheirVorticity) {
  const double dp = 0.02, h = 1.3 * dp, rho = 1000.0;
  std::vector<Eigen::Vector3f> x, v;
  lattice(2, 16, dp, Eigen::Vector3d::Zero(), x, v);
  for (auto& u : v)
    u = {2.0f, -1.0f, 0.0f};
  for (float w : vorticity(x, v, {}, rho * dp * dp, rho, h, 2))
    ASSERT_NEAR(w, 0.0f, 1e-3f);
  for (std::size_t i = 0; i < x.size(); ++i)
    v[i] = {5.0f * x[i].y(), 0.0f, 0.0f};  // u = 5 y: w_z = -du/dy = -5
  for (float w : vorticity(x, v, {}, rho * dp * dp, rho, h, 2))
    ASSERT_NEAR(w, -5.0f, 5e-3f);
  EXPECT_FLOAT_EQ(speeds({{3.0f, 4.0f, 0.0f}})[0], 5.0f);
  const auto r = finiteRange({1.0f, NAN, -2.0f, INFINITY});
  EXPECT_EQ(r.first, -2.0f);
  EXPECT_EQ(r.second, 1.0f);
  EXPECT_EQ(parseParticleField("vorticity"), ParticleField::Vorticity);
}

}  // namespace
}  // namespace sluice::render
