#pragma once
/// @file
/// Particles to level set to mesh. The only module that includes OpenVDB, and only in its .cpp
/// files: this header is light on purpose.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "render/common/mesh.h"
#include "render/surface/tagging.h"
#include "sim/frame.h"

namespace sluice::surface {

/// How the particles become a smooth level set.
enum class SmoothMethod {
  /// Union of spheres, then dilate / mean-curvature flow / erode with a volume calibration.
  FilterChain,
  /// Zhu & Bridson 2005 averaged positions and radii (openvdb::points::rasterizeSmoothSpheres):
  /// each point of space sees the kernel-weighted mean of the nearby particles as one sphere.
  AveragedPositions,
};

/// How the level set becomes triangles.
enum class Mesher {
  /// Sluice's own (render/surface/mesher.h): volumeToMesh's uniform mesh, built leaf by leaf
  /// with its vertex normals; the mesh of adaptivity 0.
  Sluice,
  /// openvdb::tools::volumeToMesh; the mesh of every adaptivity > 0.
  OpenVdb,
};

struct SurfaceParams {
  double voxelRatio = 0.5;         ///< voxel size / particle spacing (dimensionless)
  double radiusRatio = 1.0;        ///< particle sphere radius / particle spacing (dimensionless)
  double adaptivity = 0.0;         ///< volumeToMesh adaptivity, 0..1 (> 0: Mesher::OpenVdb)
  Mesher mesher = Mesher::Sluice;  ///< the mesher at adaptivity 0
  int smoothIterations = 2;        ///< level-set smoothing passes (0: none; FilterChain only)
  SmoothMethod method = SmoothMethod::FilterChain;
  /// Averaged positions: kernel support over particle spacing (dimensionless, >= radius_ratio).
  double averagingRatio = 2.0;
  /// Rasterise only the tagged (surface) particles as spheres and fill the interior from the
  /// untagged ones' voxels; false rasterises every particle (the reference, several times slower).
  bool taggedRaster = true;
  TaggingParams tagging;  ///< which particles are surface particles

  /// Every problem found, as "<json path>: <what is wrong>". Empty when valid.
  std::vector<std::string> validate() const;
};

/// What the reconstruction did, for run.json.
struct SurfaceStats {
  std::size_t particlesRasterized = 0;
  std::size_t particlesDropped = 0;  ///< particles OpenVDB ignored (too small for the voxel)
  std::size_t particlesTagged = 0;   ///< surface particles (frame.surfaceTags or tagSurface)
  /// Spray particles given their own volume-equivalent sphere instead of the smoothing (no other
  /// particle within 2 (r + dp/2) for the filter chain, 2 averaging supports for averaged
  /// positions; see docs/surface.md). Included in particlesRasterized.
  std::size_t particlesIsolated = 0;
  std::size_t activeVoxels = 0;
  std::size_t triangles = 0;
  double tagSeconds = 0.0;  ///< s, wall time: surface tagging (when the frame had no tags), spray
  double rasterSeconds = 0.0;  ///< s, wall time: particles to level set (and interior trim)
  double smoothSeconds = 0.0;  ///< s, wall time: normalisation, smoothing chain, volume erosion
  double meshSeconds = 0.0;    ///< s, wall time: volumeToMesh, triangles, normals
};

/// Reconstructs the free surface of a 3D frame as a closed triangle mesh (CCW from outside).
/// The surface particles are `frame.surfaceTags` when the frame carries them (tagFrame), else
/// tagSurface(frame, params.tagging) computed here (and not kept: tag the frame first to see them).
/// Throws InputError (every problem of `params`, or a frame without a spacing), NumericalError (a
/// non-finite position) or Error (a 2D frame, or tags not one per particle). An empty frame gives
/// an empty mesh.
render::Mesh reconstructSurface(const sim::ParticleFrame& frame, const SurfaceParams& params,
                                SurfaceStats* stats = nullptr);

/// Same, and also writes the smoothed level set (one FloatGrid named "surface", world units,
/// negative inside) to `vdbPath` as an OpenVDB file, atomically. An empty frame writes an empty
/// grid. Throws InputError when the file cannot be written.
render::Mesh reconstructSurface(const sim::ParticleFrame& frame, const SurfaceParams& params,
                                SurfaceStats* stats, const std::filesystem::path& vdbPath);

/// Writes `mesh` as binary little-endian PLY (float x y z, float nx ny nz when there is one
/// normal per vertex, uchar-count uint triangle lists), atomically. Throws InputError when the
/// file cannot be written.
void writePly(const std::filesystem::path& path, const render::Mesh& mesh);

/// Calls `write` on `path` + ".tmp", then renames it over `path`, so a reader never sees a
/// partial file; the temporary is removed if `write` throws. Throws InputError when the rename
/// fails.
void writeFileAtomically(const std::filesystem::path& path,
                         const std::function<void(const std::filesystem::path&)>& write);

}  // namespace sluice::surface
