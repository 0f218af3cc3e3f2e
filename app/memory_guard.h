#pragma once
/// @file
/// The memory guard: before a run (or `sluice check`) allocates anything, its memory (solver,
/// surface reconstruction, renderer) is estimated from the scene and compared with what this
/// process may use. A scene that would not
/// fit is refused with the estimate (InputError, exit 2) instead of failing mid-allocation or
/// driving the machine into swap. docs/robustness.md gives the constants and their measurement.

#include <string>

#include "app/scene.h"

namespace sluice::app {

/// What a run of a scene will take, estimated from the scene alone: the solver's state, the
/// surface reconstruction of a frame and the renderer. docs/robustness.md gives the constants and
/// their measurement.
struct MemoryEstimate {
  double fluidParticles = 0;     ///< as the loader counts the fluid blocks
  double boundaryParticles = 0;  ///< walls (and lid): layers x wall area / spacing^(dim-1)
  double obstacleParticles = 0;  ///< obstacles: the shell `layers` spacings deep, / spacing^dim
  double gridCells = 0;          ///< the neighbour grid: container plus walls, cells of 1 support
  double bytesPerFluid = 0;      ///< per fluid particle (state, pair record, neighbour list)
  double bytesPerBoundary = 0;  ///< per boundary particle, walls and obstacles (state, pair record)
  double bytesPerCell = 0;      ///< per grid cell (cell starts, flags, list offsets)
  /// 3D surface reconstruction (0 when no frame needs it), of the fluid as it starts: the level
  /// set's voxels over the fluid's volume (filled, then trimmed to the band) and over its surface
  /// (narrow band, mesh and the mesh's copies in the renderer), voxels of /surface/voxel_ratio.
  double surfaceVolumeVoxels = 0;
  double surfaceAreaVoxels = 0;  ///< the fluid blocks' surface area / voxel^2
  double bytesPerVolumeVoxel = 0;
  double bytesPerAreaVoxel = 0;
  double surfaceFixedBytes = 0;  ///< the reconstruction's working set that does not scale
  /// The renderer (0 when nothing is rendered): its framebuffers at the scene's size and
  /// anti-aliasing, the shadow maps, the read-back image, and the OSMesa context and shaders.
  double pixels = 0;
  double bytesPerPixel = 0;
  double shadowTexels = 0;  ///< max(shadow_map_size, 1024)^2 (the renderer starts with 1024)
  double bytesPerShadowTexel = 0;
  double rendererBytes = 0;  ///< context, compiled shaders, llvmpipe's own buffers

  double solverBytes() const {
    return fluidParticles * bytesPerFluid +
           (boundaryParticles + obstacleParticles) * bytesPerBoundary + gridCells * bytesPerCell;
  }
  double surfaceBytes() const {
    return surfaceVolumeVoxels * bytesPerVolumeVoxel + surfaceAreaVoxels * bytesPerAreaVoxel +
           surfaceFixedBytes;
  }
  double renderBytes() const {
    return pixels * bytesPerPixel + shadowTexels * bytesPerShadowTexel + rendererBytes;
  }
  double bytes() const { return solverBytes() + surfaceBytes() + renderBytes(); }
  /// "about 1.2 GiB (solver 1.1 GiB: 24000 fluid particles x 800 B + ...; surface 50 MiB: ...;
  /// frames 95 MiB: ...)"; a part the run does not have is left out.
  std::string describe() const;
};

/// The memory this process may still allocate, and which limit decides it.
struct MemoryLimit {
  double bytes = 0;    ///< +inf when nothing could be read
  std::string source;  ///< "MemAvailable", "cgroup memory.max", "RLIMIT_AS"
};

/// `simulate` false: a re-render from the cache (sluice render), which runs no solver.
MemoryEstimate estimateMemory(const Scene& scene, bool simulate = true);

/// The smallest of MemAvailable (/proc/meminfo), the cgroup's memory.max minus its current use
/// (cgroup v2, or v1's memory.limit_in_bytes), and RLIMIT_AS minus this process's address space
/// (VmSize).
MemoryLimit memoryLimit();

/// Throws InputError "<scene file>: the run would need about ..., more than the ... this
/// process may use (<source>)" when estimateMemory(scene, simulate) exceeds `limit`, with a hint
/// at the part that needs most.
void checkMemory(const Scene& scene, const MemoryLimit& limit, bool simulate = true);

/// "1.5 GiB", "230 MiB", "12 KiB".
std::string formatBytes(double bytes);

}  // namespace sluice::app
