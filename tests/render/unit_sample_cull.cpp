// PixelCentreCuller (render/gl/sample_cull.h): a triangle that covers a pixel centre is never
// dropped (against an exact reference in double precision), and triangles between the centres
// are. The renderer-level check that the frame is the same byte for byte is in render_mesh.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "render/gl/sample_cull.h"

namespace sluice::render {
namespace {

using Triangles = TriangleList;

/// Clip transform that maps window coordinates (x, y in pixels of a width x height target, z
/// ignored) to themselves: NDC = 2 p / size - 1, w = 1.
Eigen::Matrix4f windowToClip(int width, int height) {
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  m(0, 0) = 2.0f / static_cast<float>(width);
  m(0, 3) = -1.0f;
  m(1, 1) = 2.0f / static_cast<float>(height);
  m(1, 3) = -1.0f;
  return m;
}

/// Kept triangles (as indices into `triangles`) of a soup given in window coordinates.
std::vector<std::size_t> keptOf(const std::vector<Eigen::Vector3f>& vertices,
                                const Triangles& triangles, int width, int height) {
  PixelCentreCuller culler;
  std::vector<std::uint32_t> out = {7, 7, 7};  // appended to, never cleared
  culler.cull(vertices, triangles, windowToClip(width, height), width, height, out);
  EXPECT_EQ(out.size() % 3, 0u);
  EXPECT_EQ(out[0], 7u);
  std::vector<std::size_t> kept;
  std::size_t next = 0;
  for (std::size_t i = 3; i < out.size(); i += 3) {
    while (next < triangles.size() &&
           !(triangles[next][0] == out[i] && triangles[next][1] == out[i + 1] &&
             triangles[next][2] == out[i + 2]))
      ++next;
    EXPECT_LT(next, triangles.size()) << "output not in input order";
    kept.push_back(next++);
  }
  return kept;
}

/// Exact: does the closed triangle hold a pixel centre of the target (double precision)?
bool coversACentre(const Eigen::Vector3f& a3, const Eigen::Vector3f& b3, const Eigen::Vector3f& c3,
                   int width, int height) {
  const Eigen::Vector2d a = a3.head<2>().cast<double>(), b = b3.head<2>().cast<double>(),
                        c = c3.head<2>().cast<double>();
  const auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) {
    return u.x() * v.y() - u.y() * v.x();
  };
  const double area = cross(b - a, c - a);
  if (area == 0.0) return false;
  const double s = area > 0.0 ? 1.0 : -1.0;
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const Eigen::Vector2d p(x + 0.5, y + 0.5);
      if (s * cross(b - a, p - a) >= 0.0 && s * cross(c - b, p - b) >= 0.0 &&
          s * cross(a - c, p - c) >= 0.0)
        return true;
    }
  }
  return false;
}

TEST(SampleCull, KnownTriangles) {
  const int w = 16, h = 8;
  std::vector<Eigen::Vector3f> v = {
      // 0-2: small, strictly between the centres (2.5, 1.5), (3.5, 1.5), ...: dropped
      {2.6f, 1.6f, 0.0f},
      {3.4f, 1.6f, 0.0f},
      {3.0f, 2.4f, 0.0f},
      // 3-5: small, holds the centre (5.5, 3.5): kept
      {5.2f, 3.2f, 0.0f},
      {5.9f, 3.3f, 0.0f},
      {5.5f, 3.9f, 0.0f},
      // 6-8: the same, wound the other way: kept (two-sided)
      {5.2f, 3.2f, 0.0f},
      {5.5f, 3.9f, 0.0f},
      {5.9f, 3.3f, 0.0f},
      // 9-11: holds a centre but lies outside the target: dropped
      {20.2f, 3.2f, 0.0f},
      {20.9f, 3.3f, 0.0f},
      {20.5f, 3.9f, 0.0f},
      // 12-14: degenerate (a line through a centre): kept, conservatively
      {7.0f, 4.5f, 0.0f},
      {7.5f, 4.5f, 0.0f},
      {8.0f, 4.5f, 0.0f},
      // 15-17: large: kept without the edge test
      {0.0f, 0.0f, 0.0f},
      {15.0f, 0.0f, 0.0f},
      {0.0f, 7.0f, 0.0f},
      // 18-20: a centre 0.01 pixel outside an edge (within the margin): kept
      {9.51f, 1.2f, 0.0f},
      {9.51f, 1.8f, 0.0f},
      {9.9f, 1.5f, 0.0f},
      // 21-23: a centre 0.1 pixel outside an edge: dropped
      {9.6f, 5.2f, 0.0f},
      {9.6f, 5.8f, 0.0f},
      {9.95f, 5.5f, 0.0f},
      // 24-26: the centre (10.5, 6.5) is in the box but 0.07 pixel outside the long edge:
      // dropped by the edge test
      {10.2f, 6.1f, 0.0f},
      {10.8f, 6.1f, 0.0f},
      {10.2f, 6.7f, 0.0f},
  };
  Triangles t;
  for (std::uint32_t i = 0; i < v.size(); i += 3)
    t.push_back({i, i + 1, i + 2});
  EXPECT_EQ(keptOf(v, t, w, h), (std::vector<std::size_t>{1, 2, 4, 5, 6}));
}

TEST(SampleCull, VerticesAtOrBehindTheEyeAreKept) {
  // A perspective-like transform: w = z. A triangle with a vertex at z <= 0 is kept whatever
  // its other vertices project to.
  Eigen::Matrix4f m = Eigen::Matrix4f::Zero();
  m(0, 0) = 1.0f;
  m(1, 1) = 1.0f;
  m(2, 2) = 1.0f;
  m(3, 2) = 1.0f;
  const std::vector<Eigen::Vector3f> v = {
      {0.001f, 0.001f, 1.0f}, {0.002f, 0.001f, 1.0f}, {0.001f, 0.002f, -1.0f},  // behind: kept
      {0.001f, 0.001f, 1.0f}, {0.002f, 0.001f, 1.0f}, {0.001f, 0.002f, 1.0f},   // tiny: dropped
  };
  const Triangles t = {{0, 1, 2}, {3, 4, 5}};
  PixelCentreCuller culler;
  std::vector<std::uint32_t> out;
  culler.cull(v, t, m, 64, 64, out);
  EXPECT_EQ(out, (std::vector<std::uint32_t>{0, 1, 2}));
}

TEST(SampleCull, NeverDropsACoveringTriangleAndDropsMostOthers) {
  // 20,000 random triangles of 0.1 to 4 pixels across, some partly or wholly outside a 64x48
  // target. Every triangle that exactly covers a centre must be kept; of those that do not,
  // the test drops what the margin and the four-centre limit allow (measured: 83 %, the rest
  // mostly boxes of more than four centres; asserted: more than 75 %).
  const int w = 64, h = 48;
  std::mt19937 rng(12345);
  std::uniform_real_distribution<float> px(-4.0f, w + 4.0f), py(-4.0f, h + 4.0f);
  std::uniform_real_distribution<float> size(0.05f, 2.0f), unit(-1.0f, 1.0f);
  std::vector<Eigen::Vector3f> v;
  Triangles t;
  for (std::uint32_t i = 0; i < 20000; ++i) {
    const Eigen::Vector3f c(px(rng), py(rng), 0.0f);
    const float s = size(rng);
    for (int k = 0; k < 3; ++k)
      v.push_back(c + Eigen::Vector3f(s * unit(rng), s * unit(rng), 0.0f));
    t.push_back({3 * i, 3 * i + 1, 3 * i + 2});
  }
  const std::vector<std::size_t> kept = keptOf(v, t, w, h);
  std::vector<bool> isKept(t.size(), false);
  for (std::size_t k : kept)
    isKept[k] = true;
  std::size_t covering = 0, empty = 0, emptyDropped = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (coversACentre(v[t[i][0]], v[t[i][1]], v[t[i][2]], w, h)) {
      ++covering;
      EXPECT_TRUE(isKept[i]) << "triangle " << i << " covers a pixel centre but was dropped";
    } else {
      ++empty;
      emptyDropped += isKept[i] ? 0 : 1;
    }
  }
  EXPECT_GT(covering, 1000u);
  EXPECT_GT(empty, 1000u);
  const double droppedFraction = static_cast<double>(emptyDropped) / static_cast<double>(empty);
  std::printf("covering %zu, empty %zu, of those dropped %.1f %%\n", covering, empty,
              100.0 * droppedFraction);
  EXPECT_GT(droppedFraction, 0.75);
}

TEST(SampleCull, SameResultForAnyBlockSchedule) {
  // More triangles than one block (8,192), so the parallel blocks and their concatenation are
  // exercised: two runs give identical output.
  const int w = 320, h = 180;
  std::vector<Eigen::Vector3f> v;
  Triangles t;
  const int n = 150;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      v.emplace_back(10.0f + 1.3f * i, 5.0f + 0.9f * j, 0.0f);
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const auto at = [n](int x, int y) { return static_cast<std::uint32_t>(y * (n + 1) + x); };
      t.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      t.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  PixelCentreCuller culler;
  std::vector<std::uint32_t> a, b;
  culler.cull(v, t, windowToClip(w, h), w, h, a);
  culler.cull(v, t, windowToClip(w, h), w, h, b);
  EXPECT_EQ(a, b);
  // A grid of 1.3 x 0.9 pixel cells: every pixel centre it covers is in one or two triangles,
  // so fewer triangles than the 45,000 are kept, and at least one per covered centre.
  EXPECT_LT(a.size() / 3, t.size());
  EXPECT_GE(a.size() / 3, static_cast<std::size_t>(1.3 * n * 0.9 * n * 0.9));
}

TEST(SampleCull, SeveralTargetsInOnePassMatchOneAtATime) {
  // The renderer culls for the shadow map and the frame in one pass over the triangles: each
  // target's output must be what a call for it alone gives. A third target larger than
  // kMaxSize keeps every triangle.
  std::vector<Eigen::Vector3f> v;
  Triangles t;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> pos(0.0f, 1.0f), jitter(-0.004f, 0.004f);
  for (std::uint32_t i = 0; i < 30000; ++i) {
    const Eigen::Vector3f c(pos(rng), pos(rng), pos(rng));
    for (int k = 0; k < 3; ++k)
      v.push_back(c + Eigen::Vector3f(jitter(rng), jitter(rng), jitter(rng)));
    t.push_back({3 * i, 3 * i + 1, 3 * i + 2});
  }
  const CullTarget frame{windowToClip(1, 1), 320, 180};  // unit square onto the frame
  const CullTarget shadow{windowToClip(1, 1), 512, 512};
  const CullTarget huge{windowToClip(1, 1), PixelCentreCuller::kMaxSize + 1, 16};
  PixelCentreCuller culler;
  std::vector<std::uint32_t> a, b, c, alone;
  culler.cull(v, t, {frame, shadow, huge}, {&a, &b, &c});
  culler.cull(v, t, frame.viewProj, frame.width, frame.height, alone);
  EXPECT_EQ(a, alone);
  alone.clear();
  culler.cull(v, t, shadow.viewProj, shadow.width, shadow.height, alone);
  EXPECT_EQ(b, alone);
  EXPECT_LT(a.size(), b.size());  // the coarser target keeps fewer
  EXPECT_EQ(c.size(), 3 * t.size());
}

}  // namespace
}  // namespace sluice::render
