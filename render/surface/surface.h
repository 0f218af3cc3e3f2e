#pragma once
/// @file
/// Particles to level set to mesh. The only module that includes OpenVDB, and only in its .cpp
/// files: this header is light on purpose.

#include <cstddef>
#include <string>
#include <vector>

#include "render/common/mesh.h"
#include "sim/frame.h"

namespace sluice::surface {

struct SurfaceParams {
  double voxelRatio = 0.5;   ///< voxel size / particle spacing (dimensionless)
  double radiusRatio = 1.0;  ///< particle sphere radius / particle spacing (dimensionless)
  double adaptivity = 0.0;   ///< volumeToMesh adaptivity, 0..1
  int smoothIterations = 2;  ///< level-set smoothing passes (0: none)

  /// Every problem found, as "<json path>: <what is wrong>". Empty when valid.
  std::vector<std::string> validate() const;
};

/// What the reconstruction did, for run.json.
struct SurfaceStats {
  std::size_t particlesRasterized = 0;
  std::size_t particlesDropped = 0;  ///< particles OpenVDB ignored (too small for the voxel)
  std::size_t activeVoxels = 0;
  std::size_t triangles = 0;
  double rasterSeconds = 0.0;  ///< s, wall time: particles to level set (and interior trim)
  double smoothSeconds = 0.0;  ///< s, wall time: normalisation, smoothing chain, volume erosion
  double meshSeconds = 0.0;    ///< s, wall time: volumeToMesh, triangles, normals
};

/// Reconstructs the free surface of a 3D frame as a closed triangle mesh (CCW from outside).
render::Mesh reconstructSurface(const sim::ParticleFrame& frame, const SurfaceParams& params,
                                SurfaceStats* stats = nullptr);

}  // namespace sluice::surface
