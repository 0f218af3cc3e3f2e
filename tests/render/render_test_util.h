#pragma once
// Helpers shared by the render tests: known-answer geometry, the analytic sky and an independent
// camera projection (written from the OpenGL formulas, not taken from the renderer).

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdlib>

#include "render/common/image.h"
#include "render/common/mesh.h"
#include "render/gl/renderer.h"

namespace sluice::render::test {

/// UV sphere, triangles counter-clockwise seen from outside, unit outward normals.
inline Mesh uvSphere(const Eigen::Vector3f& centre, float radius, int slices, int stacks) {
  Mesh mesh;
  for (int j = 0; j <= stacks; ++j) {
    const float theta = static_cast<float>(M_PI) * j / stacks;  // from +y down
    for (int i = 0; i <= slices; ++i) {
      const float phi = 2.0f * static_cast<float>(M_PI) * i / slices;
      const Eigen::Vector3f n(std::sin(theta) * std::cos(phi), std::cos(theta),
                              -std::sin(theta) * std::sin(phi));
      mesh.vertices.push_back(centre + radius * n);
      mesh.normals.push_back(n);
    }
  }
  const auto index = [slices](int i, int j) {
    return static_cast<std::uint32_t>(j * (slices + 1) + i);
  };
  for (int j = 0; j < stacks; ++j) {
    for (int i = 0; i < slices; ++i) {
      const std::uint32_t a = index(i, j), b = index(i + 1, j), c = index(i + 1, j + 1),
                          d = index(i, j + 1);
      if (j != 0) mesh.triangles.push_back({a, d, b});
      if (j != stacks - 1) mesh.triangles.push_back({b, d, c});
    }
  }
  return mesh;
}

inline float encodeSrgb(float c) {
  c = std::clamp(c, 0.0f, 1.0f);
  return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}

inline float decodeSrgb(std::uint8_t v) {
  const float c = v / 255.0f;
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

/// Expected 8-bit background at image row `row` (top first): linear blend horizon (bottom) to
/// zenith (top) by the row's centre, sRGB encoded (see View::skyHorizonColor).
inline std::array<int, 3> expectedSky(const View& view, int row) {
  const float t = (view.height - row - 0.5f) / view.height;
  std::array<int, 3> out{};
  for (int c = 0; c < 3; ++c) {
    const float linear = (1.0f - t) * view.skyHorizonColor[c] + t * view.skyZenithColor[c];
    out[c] = static_cast<int>(std::lround(255.0f * encodeSrgb(linear)));
  }
  return out;
}

inline int maxChannelDifference(const std::uint8_t* p, const std::array<int, 3>& q) {
  int worst = 0;
  for (int c = 0; c < 3; ++c)
    worst = std::max(worst, std::abs(p[c] - q[c]));
  return worst;
}

/// Linear-RGB chromaticity r/(r+g+b) etc.: independent of how brightly the surface is lit.
inline Eigen::Vector3f chromaticity(const Eigen::Vector3f& linear) {
  return linear / std::max(linear.sum(), 1e-6f);
}
inline Eigen::Vector3f linearOf(const std::uint8_t* p) {
  return {decodeSrgb(p[0]), decodeSrgb(p[1]), decodeSrgb(p[2])};
}

/// Pixel (column, row top-first) where a world point lands, from gluLookAt/gluPerspective.
inline Eigen::Vector2f project(const View& view, const Eigen::Vector3f& p) {
  const Camera& cam = view.camera;
  const Eigen::Vector3f f = (cam.target - cam.position).normalized();
  const Eigen::Vector3f s = f.cross(cam.up).normalized();
  const Eigen::Vector3f u = s.cross(f);
  const Eigen::Vector3f d = p - cam.position;
  const float depth = d.dot(f);
  const float tanHalf = std::tan(0.5f * cam.fovYDegrees * static_cast<float>(M_PI) / 180.0f);
  const float aspect = static_cast<float>(view.width) / view.height;
  const float ndcX = d.dot(s) / (depth * tanHalf * aspect);
  const float ndcY = d.dot(u) / (depth * tanHalf);
  return {0.5f * (ndcX + 1.0f) * view.width, 0.5f * (1.0f - ndcY) * view.height};
}

/// Mean absolute difference over all bytes of two images of equal size.
inline double meanAbsDifference(const Image& a, const Image& b) {
  double sum = 0.0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i)
    sum += std::abs(a.rgb[i] - b.rgb[i]);
  return sum / static_cast<double>(a.rgb.size());
}

/// The 240x160 view of the effect tests: the checker floor of a 2 m container with hidden walls,
/// seen from above at an angle, lit straight down.
inline View floorView() {
  View view;
  view.width = 240;
  view.height = 160;
  view.camera.position = {0.0f, 2.5f, 2.5f};
  view.camera.target = {0.0f, 0.0f, 0.0f};
  view.camera.fovYDegrees = 45.0f;
  view.containerMin = {-1.0f, 0.0f, -1.0f};
  view.containerMax = {1.0f, 1.0f, 1.0f};
  view.walls = WallStyle::Hidden;
  view.light.direction = {0.0f, -1.0f, 0.0f};
  return view;
}

}  // namespace sluice::render::test
