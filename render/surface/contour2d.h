#pragma once
/// @file
/// 2D free surface: the water region of a 2D frame as filled triangles in the z = 0 plane
/// (marching squares), for Renderer::renderMesh. No OpenVDB.

#include <cstddef>
#include <string>
#include <vector>

#include "render/common/mesh.h"
#include "sim/frame.h"

namespace sluice::surface {

struct ContourParams {
  double cellRatio = 0.25;    ///< grid cell size over particle spacing (dimensionless)
  double supportRatio = 2.5;  ///< density kernel support over particle spacing (dimensionless)
  /// Every problem found, as "<json path>: <what is wrong>". Empty when valid.
  std::vector<std::string> validate() const;
};

struct ContourStats {
  std::size_t gridNodes = 0;
  std::size_t triangles = 0;
  double area = 0.0;  ///< m^2, area of the filled region
};

/// The water region of a 2D frame: where the relative kernel density (the field surface tagging
/// uses, 1 inside a lattice block) is at least 1/2, which puts a flat face half a spacing beyond
/// the outer particles (each particle owns a dp x dp cell), united with a disc of radius dp/2
/// around every particle so lone drops survive. Marching squares on a grid of `cellRatio * dp`
/// with linear interpolation along cell edges; each cell's inside part is a convex polygon, fanned
/// into triangles (runs of full cells merged into one quad). Triangles are counter-clockwise seen
/// from +z, normals +z. Deterministic. Throws InputError (invalid params, no spacing),
/// NumericalError (a non-finite position) or Error (a 3D frame).
render::Mesh contourRegion2d(const sim::ParticleFrame& frame, const ContourParams& params,
                             ContourStats* stats = nullptr);

}  // namespace sluice::surface
