#pragma once
/// @file
/// The memory guard: before a run (or `sluice check`) allocates anything, the solver's memory is
/// estimated from the scene and compared with what this process may use. A scene that would not
/// fit is refused with the estimate (InputError, exit 2) instead of failing mid-allocation or
/// driving the machine into swap. docs/robustness.md gives the constants and their measurement.

#include <string>

#include "app/scene.h"

namespace sluice::app {

/// What the solver's state of a scene will take, estimated from the scene alone.
struct MemoryEstimate {
  double fluidParticles = 0;     ///< as the loader counts the fluid blocks
  double boundaryParticles = 0;  ///< walls (and lid): layers x wall area / spacing^(dim-1)
  double gridCells = 0;          ///< the neighbour grid: container plus walls, cells of 1 support
  double bytesPerFluid = 0;      ///< per fluid particle (state, pair record, neighbour list)
  double bytesPerBoundary = 0;   ///< per boundary particle (state, pair record)
  double bytesPerCell = 0;       ///< per grid cell (cell starts, flags, list offsets)
  double bytes() const {
    return fluidParticles * bytesPerFluid + boundaryParticles * bytesPerBoundary +
           gridCells * bytesPerCell;
  }
  /// "about 1.2 GiB (24000 fluid x 500 B + 41208 boundary x 200 B + grid 9261 cells x 64 B)".
  std::string describe() const;
};

/// The memory this process may still allocate, and which limit decides it.
struct MemoryLimit {
  double bytes = 0;    ///< +inf when nothing could be read
  std::string source;  ///< "MemAvailable", "cgroup memory.max", "RLIMIT_AS"
};

MemoryEstimate estimateMemory(const Scene& scene);

/// The smallest of MemAvailable (/proc/meminfo), the cgroup's memory.max minus its current use
/// (cgroup v2, or v1's memory.limit_in_bytes), and RLIMIT_AS minus this process's address space
/// (VmSize).
MemoryLimit memoryLimit();

/// Throws InputError "<scene file>: the solver would need about ..., more than the ... this
/// process may use (<source>)" when estimateMemory(scene) exceeds `limit`.
void checkMemory(const Scene& scene, const MemoryLimit& limit);

/// "1.5 GiB", "230 MiB", "12 KiB".
std::string formatBytes(double bytes);

}  // namespace sluice::app
