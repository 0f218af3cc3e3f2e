#pragma once
/// @file
/// Vertex normals for meshes that arrive without them.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "render/common/mesh.h"

namespace sluice::render {

/// Area-weighted vertex normals: each triangle adds its unnormalised cross product (twice its
/// area times its unit normal) to its three corners, so large triangles dominate and slivers
/// from marching cubes do not tilt the shading. Follows the winding: counter-clockwise seen from
/// outside gives outward normals. A vertex touched only by degenerate triangles (or by none) gets
/// +y, so the result is always unit length. Indices must be in range (the caller checks).
/// Into `normals` (resized; reusing its storage saves a large mesh's page faults every frame).
inline void areaWeightedNormals(const Mesh& mesh, std::vector<Eigen::Vector3f>& normals) {
  normals.assign(mesh.vertices.size(), Eigen::Vector3f::Zero());
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.vertices[t[0]];
    const Eigen::Vector3f& b = mesh.vertices[t[1]];
    const Eigen::Vector3f& c = mesh.vertices[t[2]];
    const Eigen::Vector3f n = (b - a).cross(c - a);
    normals[t[0]] += n;
    normals[t[1]] += n;
    normals[t[2]] += n;
  }
  for (auto& n : normals) {
    const float length = n.norm();
    n = length > 0.0f && std::isfinite(length) ? Eigen::Vector3f(n / length)
                                               : Eigen::Vector3f::UnitY();
  }
}

inline std::vector<Eigen::Vector3f> areaWeightedNormals(const Mesh& mesh) {
  std::vector<Eigen::Vector3f> normals;
  areaWeightedNormals(mesh, normals);
  return normals;
}

}  // namespace sluice::render
