#include "render/gl/fxaa.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

namespace sluice::render {
namespace {

/// Luma of the image as floats 0..1, with clamped (edge-replicating) lookups.
class LumaImage {
 public:
  explicit LumaImage(const Image& image)
      : mWidth(image.width), mHeight(image.height), mLuma(std::size_t(image.width) * image.height) {
    tbb::parallel_for(tbb::blocked_range<int>(0, mHeight, 16), [&](const auto& rows) {
      for (int y = rows.begin(); y < rows.end(); ++y) {
        const std::uint8_t* p = image.pixel(0, y);
        float* l = &mLuma[std::size_t(y) * mWidth];
        for (int x = 0; x < mWidth; ++x, p += 3)
          l[x] = (0.299f * p[0] + 0.587f * p[1] + 0.114f * p[2]) * (1.0f / 255.0f);
      }
    });
  }
  float at(int x, int y) const {
    x = std::clamp(x, 0, mWidth - 1);
    y = std::clamp(y, 0, mHeight - 1);
    return mLuma[std::size_t(y) * mWidth + x];
  }
  /// Bilinear, pixel centres at integer coordinates (what a GL_LINEAR texture fetch gives).
  float sample(float x, float y) const {
    const float fx = std::floor(x), fy = std::floor(y);
    const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
    const float tx = x - fx, ty = y - fy;
    const float top = at(x0, y0) + tx * (at(x0 + 1, y0) - at(x0, y0));
    const float bottom = at(x0, y0 + 1) + tx * (at(x0 + 1, y0 + 1) - at(x0, y0 + 1));
    return top + ty * (bottom - top);
  }

 private:
  int mWidth, mHeight;
  std::vector<float> mLuma;
};

/// Search step lengths along the edge (pixels) after the first: 11 more steps, 33.5 pixels in
/// all each way (FXAA 3.11's quality presets grow their steps the same way).
constexpr float kSteps[] = {1.0f, 1.5f, 2.0f, 2.0f, 2.0f, 2.0f, 2.0f, 4.0f, 4.0f, 4.0f, 8.0f};

}  // namespace

Image fxaa(const Image& image, const FxaaParams& params) {
  Image out = image;
  if (image.width < 2 || image.height < 2) return out;
  const LumaImage luma(image);
  const int w = image.width, h = image.height;
  tbb::parallel_for(tbb::blocked_range<int>(0, h, 8), [&](const auto& rows) {
    for (int y = rows.begin(); y < rows.end(); ++y) {
      for (int x = 0; x < w; ++x) {
        const float m = luma.at(x, y);
        const float n = luma.at(x, y - 1), s = luma.at(x, y + 1);
        const float e = luma.at(x + 1, y), wl = luma.at(x - 1, y);
        const float lo = std::min({m, n, s, e, wl});
        const float hi = std::max({m, n, s, e, wl});
        const float range = hi - lo;
        if (range < std::max(params.edgeMin, hi * params.edge)) continue;
        const float nw = luma.at(x - 1, y - 1), ne = luma.at(x + 1, y - 1);
        const float sw = luma.at(x - 1, y + 1), se = luma.at(x + 1, y + 1);
        // Second differences across rows (a horizontal edge) and across columns.
        const float edgeHorizontal = std::abs(nw + sw - 2.0f * wl) +
                                     2.0f * std::abs(n + s - 2.0f * m) +
                                     std::abs(ne + se - 2.0f * e);
        const float edgeVertical = std::abs(nw + ne - 2.0f * n) +
                                   2.0f * std::abs(wl + e - 2.0f * m) +
                                   std::abs(sw + se - 2.0f * s);
        const bool horizontal = edgeHorizontal >= edgeVertical;
        // Across the edge: towards the steeper of the two neighbours.
        const float l1 = horizontal ? n : wl;
        const float l2 = horizontal ? s : e;
        const float g1 = l1 - m, g2 = l2 - m;
        const bool towards1 = std::abs(g1) >= std::abs(g2);
        const float gradientScaled = 0.25f * std::max(std::abs(g1), std::abs(g2));
        const float across = towards1 ? -1.0f : 1.0f;
        const float localAverage = 0.5f * ((towards1 ? l1 : l2) + m);
        // Walk both ways along the edge, half a pixel across it, until the luma leaves the
        // local average by a quarter of the gradient.
        const float ax = horizontal ? 0.0f : 0.5f * across;
        const float ay = horizontal ? 0.5f * across : 0.0f;
        const float dx = horizontal ? 1.0f : 0.0f, dy = horizontal ? 0.0f : 1.0f;
        float t1 = 1.0f, t2 = 1.0f;  // distance walked, pixels
        float end1 = luma.sample(x + ax - dx * t1, y + ay - dy * t1) - localAverage;
        float end2 = luma.sample(x + ax + dx * t2, y + ay + dy * t2) - localAverage;
        bool done1 = std::abs(end1) >= gradientScaled;
        bool done2 = std::abs(end2) >= gradientScaled;
        for (float step : kSteps) {
          if (done1 && done2) break;
          if (!done1) {
            t1 += step;
            end1 = luma.sample(x + ax - dx * t1, y + ay - dy * t1) - localAverage;
            done1 = std::abs(end1) >= gradientScaled;
          }
          if (!done2) {
            t2 += step;
            end2 = luma.sample(x + ax + dx * t2, y + ay + dy * t2) - localAverage;
            done2 = std::abs(end2) >= gradientScaled;
          }
        }
        // The nearer end decides: if the luma there moves away from this pixel's side of the
        // average, the pixel lies on the staircase and is blended by its place along the span.
        const bool nearer1 = t1 < t2;
        const float offsetAlong = 0.5f - std::min(t1, t2) / (t1 + t2);
        const bool centreSmaller = m < localAverage;
        const bool stairs = ((nearer1 ? end1 : end2) < 0.0f) != centreSmaller;
        float blend = stairs ? offsetAlong : 0.0f;
        const float average = (2.0f * (n + s + e + wl) + nw + ne + sw + se) / 12.0f;
        const float sub1 = std::clamp(std::abs(average - m) / range, 0.0f, 1.0f);
        const float sub2 = (-2.0f * sub1 + 3.0f) * sub1 * sub1;
        blend = std::max(blend, sub2 * sub2 * params.subpixel);
        if (!(blend > 0.0f)) continue;
        const int ox = std::clamp(x + (horizontal ? 0 : static_cast<int>(across)), 0, w - 1);
        const int oy = std::clamp(y + (horizontal ? static_cast<int>(across) : 0), 0, h - 1);
        const std::uint8_t* a = image.pixel(x, y);
        const std::uint8_t* b = image.pixel(ox, oy);
        std::uint8_t* d = out.pixel(x, y);
        for (int c = 0; c < 3; ++c)
          d[c] = static_cast<std::uint8_t>(std::lround(a[c] + blend * (float(b[c]) - float(a[c]))));
      }
    }
  });
  return out;
}

}  // namespace sluice::render
