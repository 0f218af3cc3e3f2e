// Anti-aliasing quality: FXAA (the default, render/gl/fxaa.h) and 4x MSAA against a 16x
// supersampled reference of the same frame (rendered at 4x the width and height without
// anti-aliasing, then box-filtered 4x4 in sRGB-encoded values, as the MSAA resolve averages),
// plus FXAA's known answers on small images. Numbers measured on the reference build are in
// docs/rendering.md ("Anti-aliasing").

#include <gtest/gtest.h>

#include <cstdio>

#include "render/common/image_diff.h"
#include "render/gl/fxaa.h"
#include "render/gl/renderer.h"
#include "render_test_util.h"

namespace sluice::render {
namespace {

Image boxDownsample(const Image& big, int factor) {
  Image out(big.width / factor, big.height / factor);
  for (int y = 0; y < out.height; ++y) {
    for (int x = 0; x < out.width; ++x) {
      for (int c = 0; c < 3; ++c) {
        int sum = 0;
        for (int j = 0; j < factor; ++j)
          for (int i = 0; i < factor; ++i)
            sum += big.pixel(x * factor + i, y * factor + j)[c];
        out.pixel(x, y)[c] =
            static_cast<std::uint8_t>((sum + factor * factor / 2) / (factor * factor));
      }
    }
  }
  return out;
}

View sceneView(int width, int height) {
  View view;
  view.width = width;
  view.height = height;
  view.camera.position = {1.4f, 0.9f, 2.4f};
  view.camera.target = {0.0f, -0.35f, 0.0f};
  view.containerMin = {-0.8f, -1.0f, -0.8f};
  view.containerMax = {0.8f, 0.0f, 0.8f};
  view.obstacles.push_back({{0.3f, -1.0f, -0.6f}, {0.6f, -0.5f, -0.3f}, {0.6f, 0.35f, 0.2f}});
  return view;
}

TEST(RenderAntiAlias, FxaaAndMsaaApproachASupersampledReference) {
  constexpr int kW = 320, kH = 180, kFactor = 4;
  const Mesh sphere = test::uvSphere({0.0f, -0.4f, 0.0f}, 0.55f, 96, 48);
  View big = sceneView(kW * kFactor, kH * kFactor);
  big.antialias = AntiAlias::None;
  Renderer renderer(kW, kH);
  const Image reference = boxDownsample(renderer.renderMesh(sphere, big), kFactor);
  const auto errorOf = [&](AntiAlias mode) {
    View v = sceneView(kW, kH);
    v.antialias = mode;
    v.samples = 4;
    return compareImages(renderer.renderMesh(sphere, v), reference, 8);
  };
  const ImageDiff none = errorOf(AntiAlias::None);
  const ImageDiff fx = errorOf(AntiAlias::Fxaa);
  const ImageDiff msaa = errorOf(AntiAlias::Msaa);
  std::printf(
      "against 16x supersampling: none PSNR %.2f dB SSIM %.4f >8: %zu px | FXAA %.2f dB "
      "%.4f %zu px | 4x MSAA %.2f dB %.4f %zu px\n",
      none.psnr, none.ssim, none.differingPixels, fx.psnr, fx.ssim, fx.differingPixels, msaa.psnr,
      msaa.ssim, msaa.differingPixels);
  // Measured on the reference build (docs/rendering.md): none 26.9 dB / SSIM 0.934, FXAA
  // 34.3 dB / 0.974, 4x MSAA 28.5 dB / 0.944 (MSAA's resolve is close to the box filter at
  // edges, but FXAA also blends the sub-pixel detail that both single-sample frames alias).
  // Tolerances: half the measured gains, so a broken pass (no blending, or blending away from
  // edges) fails while another Mesa's rasterisation of the edges passes.
  EXPECT_GT(fx.psnr, none.psnr + 3.5);
  EXPECT_GT(fx.ssim, none.ssim + 0.02);
  EXPECT_GT(msaa.psnr, none.psnr + 0.8);
  EXPECT_GT(fx.psnr, msaa.psnr - 3.0);
}

TEST(RenderAntiAlias, FxaaKeepsFlatImagesAndSmoothsADiagonalEdge) {
  Image flat(32, 16);
  for (std::size_t i = 0; i < flat.rgb.size(); ++i)
    flat.rgb[i] = static_cast<std::uint8_t>(40 + (i % 3) * 50);
  EXPECT_TRUE(fxaa(flat).rgb == flat.rgb);

  // A hard (aliased) edge of slope 1/4: black below, white above.
  Image edge(64, 32);
  for (int y = 0; y < edge.height; ++y)
    for (int x = 0; x < edge.width; ++x)
      for (int c = 0; c < 3; ++c)
        edge.pixel(x, y)[c] = (edge.height - 1 - y) * 4 < x + 8 ? 255 : 0;
  const Image smooth = fxaa(edge);
  int intermediate = 0, changedAway = 0;
  for (int y = 0; y < edge.height; ++y) {
    for (int x = 0; x < edge.width; ++x) {
      const int v = smooth.pixel(x, y)[0];
      if (v > 20 && v < 235) ++intermediate;
      // Pixels with no edge in their 3x3 neighbourhood keep their bytes.
      bool nearEdge = false;
      for (int j = -1; j <= 1; ++j)
        for (int i = -1; i <= 1; ++i) {
          const int xx = std::clamp(x + i, 0, edge.width - 1);
          const int yy = std::clamp(y + j, 0, edge.height - 1);
          nearEdge |= edge.pixel(xx, yy)[0] != edge.pixel(x, y)[0];
        }
      if (!nearEdge && smooth.pixel(x, y)[0] != edge.pixel(x, y)[0]) ++changedAway;
    }
  }
  EXPECT_GT(intermediate, 40);  // the staircase (about 2 pixels per column step) is blended
  EXPECT_EQ(changedAway, 0);
}

TEST(RenderAntiAlias, FxaaFrameRepeatsByteForByte) {
  const View view = sceneView(160, 90);
  Renderer a(view.width, view.height), b(64, 64);
  const Mesh sphere = test::uvSphere({0.0f, -0.4f, 0.0f}, 0.55f, 48, 24);
  const Image first = a.renderMesh(sphere, view);
  EXPECT_TRUE(a.renderMesh(sphere, view).rgb == first.rgb);
  EXPECT_TRUE(b.renderMesh(sphere, view).rgb == first.rgb);
}

}  // namespace
}  // namespace sluice::render
