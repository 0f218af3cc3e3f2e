#include "render/gl/sample_cull.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "common/errors.h"

namespace sluice::render {
namespace {

using Range = PixelCentreCuller::Range;

/// Triangles per block: the unit of parallel work and of the deterministic output order.
constexpr std::size_t kBlock = 8192;

/// Largest number of pixel centres in a triangle's box that are tested against its edges; a
/// triangle whose box holds more is kept without the test (it is not small).
constexpr int kMaxCandidates = 4;

/// Targets culled for in one pass (the renderer uses two: the light's and the camera's).
constexpr std::size_t kMaxTargets = 4;

float cross(float ux, float uy, float vx, float vy) {
  return ux * vy - uy * vx;
}

/// An upper bound of a vector's length (|x| + |y|), so that margins scaled by it stay
/// conservative, without a square root.
float lengthBound(float x, float y) {
  return std::abs(x) + std::abs(y);
}

/// floor(x) for x in [-1, 2^20] without a libm call (no SSE4.1 rounding in a baseline build);
/// float rounding of x + 1 can only land on an integer, never step over one, so a range of
/// pixel centres computed with it only ever grows by one.
int floorFrom(float x) {
  return static_cast<int>(x + 1.0f) - 1;
}

/// ceil(x) for x in [-1, 2^20], as floorFrom.
int ceilFrom(float x) {
  const int f = floorFrom(x);
  return static_cast<float>(f) < x ? f + 1 : f;
}

void project(const std::vector<Eigen::Vector3f>& vertices, const CullTarget& target,
             std::vector<Range>& ranges, std::vector<Eigen::Vector2f>& window) {
  ranges.resize(vertices.size());
  window.resize(vertices.size());
  const float w = static_cast<float>(target.width), h = static_cast<float>(target.height);
  const Eigen::Matrix4f& m = target.viewProj;
  constexpr float margin = kSampleCullMargin;
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, vertices.size(), 16384),
      [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t i = range.begin(); i < range.end(); ++i) {
          const Eigen::Vector3f& v = vertices[i];
          const float cx = m(0, 0) * v.x() + m(0, 1) * v.y() + m(0, 2) * v.z() + m(0, 3);
          const float cy = m(1, 0) * v.x() + m(1, 1) * v.y() + m(1, 2) * v.z() + m(1, 3);
          const float cz = m(2, 0) * v.x() + m(2, 1) * v.y() + m(2, 2) * v.z() + m(2, 3);
          const float cw = m(3, 0) * v.x() + m(3, 1) * v.y() + m(3, 2) * v.z() + m(3, 3);
          Range& r = ranges[i];
          // At or behind the eye plane, so near it that the window position is meaningless,
          // or not finite: every triangle touching it is kept (its range spans the target,
          // and the edge test keeps NaN).
          const float largest = std::max(std::max(std::abs(cx), std::abs(cy)), std::abs(cz));
          if (!(cw > 1e-6f * largest) || !std::isfinite(largest) || !std::isfinite(cw)) {
            window[i].setConstant(std::numeric_limits<float>::quiet_NaN());
            r.x0 = r.y0 = -1;
            r.x1 = static_cast<std::int16_t>(target.width);
            r.y1 = static_cast<std::int16_t>(target.height);
            continue;
          }
          const float inv = 1.0f / cw;
          const float x = (cx * inv * 0.5f + 0.5f) * w;
          const float y = (cy * inv * 0.5f + 0.5f) * h;
          window[i] = {x, y};
          // Centres k + 0.5 within the margin: k from ceil(x - m - 0.5) to floor(x + m - 0.5),
          // with the argument clamped to [-1, size] first.
          r.x0 = static_cast<std::int16_t>(ceilFrom(std::clamp(x - margin - 0.5f, -1.0f, w)));
          r.x1 = static_cast<std::int16_t>(floorFrom(std::clamp(x + margin - 0.5f, -1.0f, w)));
          r.y0 = static_cast<std::int16_t>(ceilFrom(std::clamp(y - margin - 0.5f, -1.0f, h)));
          r.y1 = static_cast<std::int16_t>(floorFrom(std::clamp(y + margin - 0.5f, -1.0f, h)));
        }
      });
}

bool mayCoverACentre(const std::array<std::uint32_t, 3>& tri, const std::vector<Range>& ranges,
                     const std::vector<Eigen::Vector2f>& window, int width, int height) {
  const Range& ra = ranges[tri[0]];
  const Range& rb = ranges[tri[1]];
  const Range& rc = ranges[tri[2]];
  const int x0 = std::max<int>(std::min(std::min(ra.x0, rb.x0), rc.x0), 0);
  const int x1 = std::min<int>(std::max(std::max(ra.x1, rb.x1), rc.x1), width - 1);
  if (x0 > x1) return false;
  const int y0 = std::max<int>(std::min(std::min(ra.y0, rb.y0), rc.y0), 0);
  const int y1 = std::min<int>(std::max(std::max(ra.y1, rb.y1), rc.y1), height - 1);
  if (y0 > y1) return false;
  if ((x1 - x0 + 1) * (y1 - y0 + 1) > kMaxCandidates) return true;
  const Eigen::Vector2f& a = window[tri[0]];
  const Eigen::Vector2f& b = window[tri[1]];
  const Eigen::Vector2f& c = window[tri[2]];
  if (std::isnan(a.x()) || std::isnan(b.x()) || std::isnan(c.x())) return true;
  constexpr float m = kSampleCullMargin;
  const float abx = b.x() - a.x(), aby = b.y() - a.y(), bcx = c.x() - b.x(), bcy = c.y() - b.y();
  const float cax = a.x() - c.x(), cay = a.y() - c.y();
  const float lab = lengthBound(abx, aby), lbc = lengthBound(bcx, bcy), lca = lengthBound(cax, cay);
  const float area2 = cross(abx, aby, -cax, -cay);
  // Nearly degenerate: the sign of the area, and so which side is inside, is not certain.
  if (!(std::abs(area2) > 2.0f * m * (lab + lbc + lca))) return true;
  const float s = area2 > 0.0f ? 1.0f : -1.0f;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const float px = static_cast<float>(x) + 0.5f, py = static_cast<float>(y) + 0.5f;
      // Signed distance (inside positive) to each edge's line, at least -m for a centre that
      // the GL's triangle may hold.
      if (s * cross(abx, aby, px - a.x(), py - a.y()) >= -m * lab &&
          s * cross(bcx, bcy, px - b.x(), py - b.y()) >= -m * lbc &&
          s * cross(cax, cay, px - c.x(), py - c.y()) >= -m * lca)
        return true;
    }
  }
  return false;
}

}  // namespace

void PixelCentreCuller::cull(const std::vector<Eigen::Vector3f>& vertices,
                             const TriangleList& triangles, const std::vector<CullTarget>& targets,
                             const std::vector<std::vector<std::uint32_t>*>& outs) {
  const std::size_t nt = targets.size();
  if (nt > kMaxTargets || outs.size() != nt)
    throw Error("PixelCentreCuller: up to " + std::to_string(kMaxTargets) +
                " targets, one output each");
  mRanges.resize(nt);
  mWindow.resize(nt);
  for (std::size_t k = 0; k < nt; ++k)
    if (targets[k].width <= kMaxSize && targets[k].height <= kMaxSize)
      project(vertices, targets[k], mRanges[k], mWindow[k]);
  std::array<bool, kMaxTargets> culled{};
  for (std::size_t k = 0; k < nt; ++k)
    culled[k] = targets[k].width <= kMaxSize && targets[k].height <= kMaxSize;
  const std::size_t n = triangles.size();
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  mKept.resize(n * nt);
  mCount.assign((blocks + 1) * nt, 0);  // [target][block + 1]
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t block) {
    const std::size_t begin = block * kBlock;
    const std::size_t end = std::min(begin + kBlock, n);
    std::array<std::size_t, kMaxTargets> kept{};
    for (std::size_t t = begin; t < end; ++t) {
      const auto& tri = triangles[t];
      for (std::size_t k = 0; k < nt; ++k) {
        if (!culled[k] ||
            mayCoverACentre(tri, mRanges[k], mWindow[k], targets[k].width, targets[k].height))
          mKept[k * n + begin + kept[k]++] = static_cast<std::uint32_t>(t);
      }
    }
    for (std::size_t k = 0; k < nt; ++k)
      mCount[k * (blocks + 1) + block + 1] = kept[k];
  });
  for (std::size_t k = 0; k < nt; ++k) {
    std::size_t* count = &mCount[k * (blocks + 1)];
    for (std::size_t b = 0; b < blocks; ++b)
      count[b + 1] += count[b];
    std::vector<std::uint32_t>& out = *outs[k];
    const std::size_t base = out.size();
    out.resize(base + 3 * count[blocks]);
    const std::uint32_t* keptOf = mKept.data() + k * n;
    tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t block) {
      std::uint32_t* dst = out.data() + base + 3 * count[block];
      const std::uint32_t* src = keptOf + block * kBlock;
      for (std::size_t i = 0, m = count[block + 1] - count[block]; i < m; ++i) {
        const auto& tri = triangles[src[i]];
        dst[3 * i + 0] = tri[0];
        dst[3 * i + 1] = tri[1];
        dst[3 * i + 2] = tri[2];
      }
    });
  }
}

}  // namespace sluice::render
