#pragma once
/// @file
/// Internal to sluice::surface (includes OpenVDB): Sluice's own mesher of a level set's zero
/// crossing, the uniform (adaptivity 0) mesh of openvdb::tools::volumeToMesh built per leaf with
/// its vertex normals (docs/surface.md, "The mesher").

#include <openvdb/openvdb.h>

#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "render/common/mesh.h"

namespace sluice::surface::detail {

/// What meshZeroCrossing found, for tests and docs.
struct MesherStats {
  std::size_t regions = 0;         ///< leaf-sized blocks of cells visited (leaves and tiles)
  std::size_t ambiguousCells = 0;  ///< cells with a face whose corners alternate in sign
  std::size_t splitFaces = 0;      ///< ambiguous faces given an extra vertex
  /// Wall s of each step: listing the regions, counting (pass 1), allocating the mesh, vertices
  /// and polygons (pass 2), splitting the quads (pass 3).
  double seconds[5] = {0, 0, 0, 0, 0};
};

/// The closed triangle mesh of the zero crossing of `grid` (inside negative, as
/// openvdb::tools::isInsideValue), in world space, counter-clockwise seen from outside:
/// - one vertex per patch of each cell the surface crosses, at the mean of the patch's edge
///   crossings (linear in the corner values), the vertex of volumeToMesh at adaptivity 0;
/// - one quad per crossing edge joining the patches of its four cells, split into two triangles
///   along its shorter diagonal;
/// - a cell face whose corners alternate in sign joins its inside corners where the asymptotic
///   decider says the bilinear surface does (its saddle is inside);
/// - where the two cells sharing such a face each put both of its contour segments into one
///   patch, the edge between their two vertices would border four quads: one segment gets a
///   vertex of its own (the middle of its two crossings), which turns its two quads into
///   pentagons, so the mesh stays manifold;
/// - `mesh.normals`: the unit gradient at each vertex, central differences of trilinear samples
///   half a voxel apart (openvdb::tools::BoxSampler), zero where the gradient is.
/// Deterministic: the same grid gives the same mesh, in the same order, on any thread count.
void meshZeroCrossing(const openvdb::FloatGrid& grid, render::Mesh& mesh,
                      MesherStats* stats = nullptr);

/// The unit gradient of `grid` at each of `points` (world space), as meshZeroCrossing's normals:
/// for the points of openvdb::tools::volumeToMesh, which come leaf by leaf, so that each thread
/// gathers the window of a leaf once for the dozens of points in it. A point whose leaf is a tile
/// (not seen on the bench frames) samples through an accessor (BoxSampler), the same values.
void vertexNormals(const openvdb::FloatGrid& grid, const std::vector<openvdb::Vec3s>& points,
                   std::vector<Eigen::Vector3f>& normals);

}  // namespace sluice::surface::detail
