#pragma once
/// @file
/// Triangle mesh handed from surface reconstruction to the renderer. Plain value type.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace sluice::render {

/// Indexed triangle mesh in world coordinates (metres). Triangles are wound counter-clockwise
/// seen from outside the fluid (OpenGL's default front face); normals point out of the fluid.
struct Mesh {
  std::vector<Eigen::Vector3f> vertices;  ///< m
  /// Unit, one per vertex. May be empty (or any other size than vertices): the renderer then
  /// computes area-weighted normals (render/common/mesh_normals.h).
  std::vector<Eigen::Vector3f> normals;
  std::vector<std::array<std::uint32_t, 3>> triangles;

  bool empty() const { return triangles.empty(); }
};

}  // namespace sluice::render
