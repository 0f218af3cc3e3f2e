#pragma once
/// @file
/// Offscreen OpenGL renderer on OSMesa (llvmpipe). Knows meshes, discs and images; nothing of
/// particle physics.

#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "render/common/image.h"
#include "render/common/mesh.h"

namespace sluice::render {

struct Camera {
  Eigen::Vector3f position{0.0f, 1.0f, 3.0f};  ///< m
  Eigen::Vector3f target{0.0f, 0.0f, 0.0f};    ///< m
  Eigen::Vector3f up{0.0f, 1.0f, 0.0f};
  float fovYDegrees = 45.0f;  ///< vertical field of view, degrees
};

struct Light {
  Eigen::Vector3f direction{-0.4f, -1.0f, -0.3f};  ///< direction the light travels (world)
  Eigen::Vector3f color{1.0f, 1.0f, 1.0f};         ///< linear RGB
  float intensity = 1.0f;
};

/// What the renderer needs to know of a scene, besides the geometry.
struct View {
  int width = 640;   ///< pixels
  int height = 360;  ///< pixels
  Camera camera;
  Light light;
  Eigen::Vector3f waterColor{0.15f, 0.45f, 0.75f};  ///< linear RGB
  /// Background gradient, linear RGB: the bottom image row is skyHorizonColor, the top row
  /// skyZenithColor, linear in between (by pixel row). Water reflects the same two colours by the
  /// elevation of the reflected ray.
  Eigen::Vector3f skyHorizonColor{0.78f, 0.85f, 0.93f};
  Eigen::Vector3f skyZenithColor{0.28f, 0.46f, 0.76f};
  bool drawContainer = true;                       ///< draw the tank floor (and wall outlines)
  Eigen::Vector3f containerMin{0.0f, 0.0f, 0.0f};  ///< m
  Eigen::Vector3f containerMax{1.0f, 1.0f, 1.0f};  ///< m
};

/// Owns one OSMesa context and its compiled shaders; reuse it for every frame of a run.
class Renderer {
 public:
  /// Creates the context for images of the given size. Throws Error if OSMesa fails.
  Renderer(int width, int height);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  /// Shades a water mesh with one light and a sky gradient, with the container floor.
  Image renderMesh(const Mesh& mesh, const View& view);

  /// 2D scenes: particles drawn as discs of the given radius (m) seen from the front (+z).
  Image renderDiscs(const std::vector<Eigen::Vector3f>& centres, float radius, const View& view);

  /// GL_RENDERER and GL_VERSION strings, for run.json.
  std::string rendererString() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> mImpl;
};

}  // namespace sluice::render
