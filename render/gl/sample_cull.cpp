#include "render/gl/sample_cull.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>

namespace sluice::render {
namespace {

/// Triangles per block: the unit of parallel work and of the deterministic output order.
constexpr std::size_t kBlock = 8192;

/// Largest number of pixel centres in a triangle's box that are tested against its edges; a
/// triangle whose box holds more is kept without the test (it is not small).
constexpr int kMaxCandidates = 4;

float cross(const Eigen::Vector2f& u, const Eigen::Vector2f& v) {
  return u.x() * v.y() - u.y() * v.x();
}

/// An upper bound of the length (|x| + |y|), so that margins scaled by it stay conservative,
/// without a square root.
float lengthBound(const Eigen::Vector2f& u) {
  return std::abs(u.x()) + std::abs(u.y());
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

bool mayCoverACentre(const Eigen::Vector2f& a, const Eigen::Vector2f& b, const Eigen::Vector2f& c,
                     float width, float height) {
  if (!(a.allFinite() && b.allFinite() && c.allFinite())) return true;  // near or behind the eye
  constexpr float m = kSampleCullMargin;
  // Pixel centres k + 0.5 inside the widened box, k within the target: k from ceil(lo) to
  // floor(hi), with lo and hi clamped to [-1, size] first.
  const float loX = std::clamp(std::min(std::min(a.x(), b.x()), c.x()) - m - 0.5f, -1.0f, width);
  const float hiX = std::clamp(std::max(std::max(a.x(), b.x()), c.x()) + m - 0.5f, -1.0f, width);
  const int x0 = std::max(ceilFrom(loX), 0);
  const int x1 = std::min(floorFrom(hiX), static_cast<int>(width) - 1);
  if (x0 > x1) return false;
  const float loY = std::clamp(std::min(std::min(a.y(), b.y()), c.y()) - m - 0.5f, -1.0f, height);
  const float hiY = std::clamp(std::max(std::max(a.y(), b.y()), c.y()) + m - 0.5f, -1.0f, height);
  const int y0 = std::max(ceilFrom(loY), 0);
  const int y1 = std::min(floorFrom(hiY), static_cast<int>(height) - 1);
  if (y0 > y1) return false;
  if ((x1 - x0 + 1) * (y1 - y0 + 1) > kMaxCandidates) return true;
  const Eigen::Vector2f ab = b - a, bc = c - b, ca = a - c;
  const float lab = lengthBound(ab), lbc = lengthBound(bc), lca = lengthBound(ca);
  const float area2 = cross(ab, -ca);
  // Nearly degenerate: the sign of the area, and so which side is inside, is not certain.
  if (!(std::abs(area2) > 2.0f * m * (lab + lbc + lca))) return true;
  const float s = area2 > 0.0f ? 1.0f : -1.0f;
  for (int y = y0; y <= y1; ++y) {
    for (int x = x0; x <= x1; ++x) {
      const Eigen::Vector2f p(static_cast<float>(x) + 0.5f, static_cast<float>(y) + 0.5f);
      // Signed distance (inside positive) to each edge's line, at least -m for a centre that
      // the GL's triangle may hold.
      if (s * cross(ab, p - a) >= -m * lab && s * cross(bc, p - b) >= -m * lbc &&
          s * cross(ca, p - c) >= -m * lca)
        return true;
    }
  }
  return false;
}

}  // namespace

void PixelCentreCuller::cull(const std::vector<Eigen::Vector3f>& vertices,
                             const std::vector<std::array<std::uint32_t, 3>>& triangles,
                             const Eigen::Matrix4f& viewProj, int width, int height,
                             std::vector<std::uint32_t>& out) {
  const float w = static_cast<float>(width), h = static_cast<float>(height);
  std::vector<Eigen::Vector2f>& window = mWindow;
  window.resize(vertices.size());
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, vertices.size(), 16384),
      [&](const tbb::blocked_range<std::size_t>& range) {
        for (std::size_t i = range.begin(); i < range.end(); ++i) {
          const Eigen::Vector4f clip = viewProj * vertices[i].homogeneous();
          // Kept unconditionally: at or behind the eye plane, or so near it that
          // the window position is meaningless.
          if (!(clip.w() > 1e-6f * clip.head<3>().cwiseAbs().maxCoeff()) || !clip.allFinite()) {
            window[i].setConstant(std::numeric_limits<float>::quiet_NaN());
            continue;
          }
          const float inv = 1.0f / clip.w();
          window[i] = {(clip.x() * inv * 0.5f + 0.5f) * w, (clip.y() * inv * 0.5f + 0.5f) * h};
        }
      });
  const std::size_t blocks = (triangles.size() + kBlock - 1) / kBlock;
  std::vector<std::uint32_t>& kept = mKept;
  kept.resize(triangles.size());
  std::vector<std::size_t>& count = mCount;
  count.assign(blocks + 1, 0);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t block) {
    const std::size_t begin = block * kBlock;
    const std::size_t end = std::min(begin + kBlock, triangles.size());
    std::size_t n = 0;
    for (std::size_t t = begin; t < end; ++t) {
      const auto& tri = triangles[t];
      if (mayCoverACentre(window[tri[0]], window[tri[1]], window[tri[2]], w, h))
        kept[begin + n++] = static_cast<std::uint32_t>(t);
    }
    count[block + 1] = n;
  });
  for (std::size_t b = 0; b < blocks; ++b)
    count[b + 1] += count[b];
  const std::size_t base = out.size();
  out.resize(base + 3 * count[blocks]);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t block) {
    std::uint32_t* dst = out.data() + base + 3 * count[block];
    const std::uint32_t* src = kept.data() + block * kBlock;
    for (std::size_t i = 0, n = count[block + 1] - count[block]; i < n; ++i) {
      const auto& tri = triangles[src[i]];
      dst[3 * i + 0] = tri[0];
      dst[3 * i + 1] = tri[1];
      dst[3 * i + 2] = tri[2];
    }
  });
}

}  // namespace sluice::render
