#include "app/memory_guard.h"

#include <sys/resource.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include "app/run.h"
#include "common/errors.h"

namespace sluice::app {
namespace {

// Bytes per fluid particle, boundary particle and grid cell of the WCSPH solver, measured with
// Simulation::memoryBytes() on dam breaks of 10^4 to 10^5 particles (docs/robustness.md) and
// rounded up: the SoA state, the 32-byte pair record, sort keys and order, and for a fluid
// particle its neighbour list (about 74 neighbours of 4 bytes in 3D at h = 1.3 dp, 21 in 2D);
// per cell the cell starts and the parallel counting sort's per-chunk counts.
constexpr double kBytesPerFluid3d = 800.0;
constexpr double kBytesPerFluid2d = 400.0;
constexpr double kBytesPerBoundary = 200.0;
constexpr double kBytesPerCell = 160.0;

// Surface reconstruction of one 3D frame, peak resident bytes: per voxel of the fluid's volume
// the float leaves the interior fill and trim pass through, per voxel^2 of its surface the narrow
// band (six voxels deep, in 8^3 leaves), OpenVDB's meshing buffers, the mesh (about two triangles
// per voxel^2) and the renderer's copies of it (interleaved vertices, index buffers, culled index
// lists), and a working set of the reconstruction that does not grow with the frame: the filter
// chain's (its level-set filter's buffers) is larger than averaged positions' since the interior
// fill and trim stopped using OpenVDB's morphology (session 5: the averaged peak fell from 13.6 to
// 6.3 MiB, the chain's stayed). Fitted to the peaks unit_memory_guard measures
// (docs/robustness.md) and rounded up.
constexpr double kBytesPerVolumeVoxel = 4.0;
constexpr double kBytesPerAreaVoxel = 400.0;
constexpr double kSurfaceBytesFilterChain = 16.0 * 1024 * 1024;
constexpr double kSurfaceBytesAveraged = 8.0 * 1024 * 1024;

// The renderer, from its framebuffers (render/gl/renderer.cpp, createTargets): single-sampled
// (FXAA or none) colour 4 + depth-stencil 4 + resolve 4 + background 4 + g-buffer position 16 and
// normal 16 + far depth 4 + water depth 4 = 56 B per pixel; MSAA with s samples 8 s + 16. Then
// the read-back 4 and the image 3, FXAA's luma 4 and output 3. A shadow map texel: depth 4 + the
// water's RG32F 8; the renderer makes a 1024-texel map when it starts and replaces it by the
// scene's size. The context, shaders and llvmpipe's own state: 47-54 MiB measured in a fresh
// process, rounded up.
constexpr double kBytesPerPixelSingle = 56.0 + 7.0;
constexpr double kBytesPerPixelFxaa = 7.0;
constexpr double kBytesPerShadowTexel = 12.0;
constexpr double kRendererBytes = 64.0 * 1024 * 1024;

/// A number from a /proc or /sys file line "Key:   123 kB", or +inf.
double readMemInfo(const char* key) {
  std::ifstream in("/proc/meminfo");
  std::string line;
  const std::string prefix = std::string(key) + ":";
  while (std::getline(in, line)) {
    if (line.rfind(prefix, 0) != 0) continue;
    std::istringstream s(line.substr(prefix.size()));
    double value = 0;
    std::string unit;
    if (!(s >> value)) break;
    s >> unit;
    return unit == "kB" ? value * 1024.0 : value;
  }
  return std::numeric_limits<double>::infinity();
}

/// The first number in a file ("max" or unreadable: +inf).
double readNumber(const char* path) {
  std::ifstream in(path);
  double value = 0;
  if (in >> value) return value;
  return std::numeric_limits<double>::infinity();
}

/// This process's address space, bytes (VmSize in /proc/self/status).
double addressSpaceInUse() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmSize:", 0) == 0) {
      std::istringstream s(line.substr(7));
      double kb = 0;
      if (s >> kb) return kb * 1024.0;
    }
  }
  return 0.0;
}

}  // namespace

std::string formatBytes(double bytes) {
  char text[64];
  if (!std::isfinite(bytes)) return "an unbounded amount";
  if (bytes >= 1024.0 * 1024 * 1024 * 1024 * 1024)
    std::snprintf(text, sizeof text, "%.3g PiB", bytes / std::pow(1024.0, 5));
  else if (bytes >= 1024.0 * 1024 * 1024 * 1024)
    std::snprintf(text, sizeof text, "%.3g TiB", bytes / std::pow(1024.0, 4));
  else if (bytes >= 1024.0 * 1024 * 1024)
    std::snprintf(text, sizeof text, "%.3g GiB", bytes / std::pow(1024.0, 3));
  else if (bytes >= 1024.0 * 1024)
    std::snprintf(text, sizeof text, "%.3g MiB", bytes / (1024.0 * 1024));
  else
    std::snprintf(text, sizeof text, "%.3g KiB", bytes / 1024.0);
  return text;
}

std::string MemoryEstimate::describe() const {
  char text[320];
  std::string out = "about " + formatBytes(bytes()) + " (";
  std::string parts;
  if (fluidParticles > 0) {
    std::snprintf(text, sizeof text,
                  "solver %s: %.10g fluid particles x %.0f B + %.10g boundary particles x %.0f B",
                  formatBytes(solverBytes()).c_str(), std::round(fluidParticles), bytesPerFluid,
                  std::round(boundaryParticles), bytesPerBoundary);
    parts += text;
    if (obstacleParticles > 0) {
      std::snprintf(text, sizeof text, " + %.10g obstacle particles x %.0f B",
                    std::round(obstacleParticles), bytesPerBoundary);
      parts += text;
    }
    std::snprintf(text, sizeof text, " + neighbour grid %.10g cells x %.0f B", gridCells,
                  bytesPerCell);
    parts += text;
  }
  if (surfaceBytes() > 0) {
    std::snprintf(text, sizeof text,
                  "%ssurface %s: %.4g voxels of fluid volume x %.0f B + %.4g voxels of surface x "
                  "%.0f B + %s",
                  parts.empty() ? "" : "; ", formatBytes(surfaceBytes()).c_str(),
                  surfaceVolumeVoxels, bytesPerVolumeVoxel, surfaceAreaVoxels, bytesPerAreaVoxel,
                  formatBytes(surfaceFixedBytes).c_str());
    parts += text;
  }
  if (renderBytes() > 0) {
    std::snprintf(text, sizeof text, "%sframes %s: %.10g pixels x %.0f B",
                  parts.empty() ? "" : "; ", formatBytes(renderBytes()).c_str(), pixels,
                  bytesPerPixel);
    parts += text;
    if (shadowTexels > 0) {
      std::snprintf(text, sizeof text, " + shadow map %.10g texels x %.0f B", shadowTexels,
                    bytesPerShadowTexel);
      parts += text;
    }
    parts += " + renderer " + formatBytes(rendererBytes);
  }
  return out + parts + ")";
}

namespace {

/// Boundary particles of one obstacle: its shell `depth` deep inside the surface, over the volume
/// of one particle (obstacleParticles() keeps the lattice points within `depth` of the surface).
/// Overlapping static obstacles share points: counting them twice errs on the safe side.
double obstacleShell(const sim::Obstacle& o, double depth, int dim) {
  constexpr double pi = 3.14159265358979323846;
  const auto inner = [depth](double extent) { return std::max(0.0, extent - 2.0 * depth); };
  switch (o.shape) {
    case sim::ObstacleShape::Box: {
      double all = 1.0, core = 1.0;
      for (int d = 0; d < dim; ++d) {
        const double e = o.box.max[d] - o.box.min[d];
        all *= e;
        core *= inner(e);
      }
      return all - core;
    }
    case sim::ObstacleShape::Sphere: {
      const double r = o.radius, c = std::max(0.0, o.radius - depth);
      return dim == 3 ? 4.0 / 3.0 * pi * (r * r * r - c * c * c) : pi * (r * r - c * c);
    }
    case sim::ObstacleShape::Cylinder: {
      const double r = o.radius, c = std::max(0.0, o.radius - depth);
      if (dim == 3) return pi * (r * r * o.length - c * c * inner(o.length));
      // 2D: a disc across the plane (axis z), else a rectangle of length x diameter.
      if (o.axis == 2) return pi * (r * r - c * c);
      return o.length * 2.0 * r - inner(o.length) * inner(2.0 * r);
    }
  }
  return 0.0;
}

}  // namespace

MemoryEstimate estimateMemory(const Scene& scene, bool simulate) {
  const sim::SimParams& p = scene.sim;
  const int dim = p.dimension;
  MemoryEstimate e;
  e.bytesPerFluid = dim == 3 ? kBytesPerFluid3d : kBytesPerFluid2d;
  e.bytesPerBoundary = kBytesPerBoundary;
  e.bytesPerCell = kBytesPerCell;
  double fluid = 0.0, fluidArea = 0.0;  // particles; m^2 of the blocks' faces (3D)
  for (const auto& block : p.fluid) {
    double count = 1.0;
    for (int d = 0; d < dim; ++d)
      count *= std::floor((block.box.max[d] - block.box.min[d]) / p.spacing + 1e-9);
    fluid += count;
    const Eigen::Vector3d x = block.box.max - block.box.min;
    fluidArea += 2.0 * (x.x() * x.y() + x.y() * x.z() + x.z() * x.x());
  }

  const StagePlan plan = planStages(scene);
  if (plan.surface) {
    const double voxel = scene.surface.voxelRatio * p.spacing;
    e.surfaceVolumeVoxels = fluid * std::pow(p.spacing / voxel, 3);
    e.surfaceAreaVoxels = fluidArea / (voxel * voxel);
    e.surfaceFixedBytes = scene.surface.method == surface::SmoothMethod::AveragedPositions
                              ? kSurfaceBytesAveraged
                              : kSurfaceBytesFilterChain;
    e.bytesPerVolumeVoxel = kBytesPerVolumeVoxel;
    e.bytesPerAreaVoxel = kBytesPerAreaVoxel;
  }
  if (plan.render) {
    const render::View& v = scene.view;
    e.pixels = static_cast<double>(v.width) * v.height;
    e.bytesPerPixel = v.antialias == render::AntiAlias::Msaa && v.samples > 1
                          ? 8.0 * v.samples + 16.0 + 7.0
                          : kBytesPerPixelSingle +
                                (v.antialias == render::AntiAlias::Fxaa ? kBytesPerPixelFxaa : 0.0);
    const double size = v.look.shadows ? std::max(v.look.shadowMapSize, 1024) : 1024;
    e.shadowTexels = size * size;
    e.bytesPerShadowTexel = kBytesPerShadowTexel;
    e.rendererBytes = kRendererBytes;
  }
  if (!simulate) return e;
  e.fluidParticles = fluid;
  for (const auto& o : p.obstacles)
    e.obstacleParticles +=
        obstacleShell(o, p.boundaryLayers * p.spacing, dim) / std::pow(p.spacing, dim);
  // Walls outside the container, boundary_layers thick: the floor and the sides up to the
  // container's top, the lid when there is one. Periodic axes have no walls there: counting
  // them anyway over-estimates, on the safe side.
  const double wall = p.boundaryLayers * p.spacing;
  Eigen::Vector3d extent = Eigen::Vector3d::Zero();
  for (int d = 0; d < dim; ++d)
    extent[d] = p.container.max[d] - p.container.min[d] + 2.0 * wall;
  const double height = p.container.max[1] - p.container.min[1];
  double area = 0.0;  // m^2 (3D) or m (2D) of wall
  if (dim == 3) {
    area = extent.x() * extent.z() * (p.lid ? 2.0 : 1.0) + 2.0 * (extent.x() + extent.z()) * height;
  } else {
    area = extent.x() * (p.lid ? 2.0 : 1.0) + 2.0 * height;
  }
  e.boundaryParticles = p.boundaryLayers * area / std::pow(p.spacing, dim - 1);
  const double support =
      (p.kernel == sim::KernelType::Gaussian ? 3.0 : 2.0) * p.smoothingRatio * p.spacing;
  e.gridCells = 1.0;
  for (int d = 0; d < dim; ++d)
    e.gridCells *= std::ceil(extent[d] / support) + 2.0;
  return e;
}

MemoryLimit memoryLimit() {
  MemoryLimit limit{readMemInfo("MemAvailable"), "MemAvailable in /proc/meminfo"};
  auto consider = [&](double bytes, const char* source) {
    if (bytes < limit.bytes) limit = {std::max(0.0, bytes), source};
  };
  // cgroup v2 (the process's own cgroup is mounted at /sys/fs/cgroup in a container), then v1.
  const double v2 = readNumber("/sys/fs/cgroup/memory.max");
  if (std::isfinite(v2)) {
    const double used = readNumber("/sys/fs/cgroup/memory.current");
    consider(v2 - (std::isfinite(used) ? used : 0.0), "the cgroup's memory.max");
  } else {
    const double v1 = readNumber("/sys/fs/cgroup/memory/memory.limit_in_bytes");
    const double used = readNumber("/sys/fs/cgroup/memory/memory.usage_in_bytes");
    if (std::isfinite(v1) && v1 < 1e18)
      consider(v1 - (std::isfinite(used) ? used : 0.0), "the cgroup's memory.limit_in_bytes");
  }
  rlimit as{};
  if (getrlimit(RLIMIT_AS, &as) == 0 && as.rlim_cur != RLIM_INFINITY)
    consider(static_cast<double>(as.rlim_cur) - addressSpaceInUse(), "RLIMIT_AS (ulimit -v)");
  return limit;
}

void checkMemory(const Scene& scene, const MemoryLimit& limit, bool simulate) {
  const MemoryEstimate e = estimateMemory(scene, simulate);
  if (e.bytes() <= limit.bytes) return;
  const double largest = std::max({e.solverBytes(), e.surfaceBytes(), e.renderBytes()});
  const char* hint = largest == e.solverBytes()
                         ? "use a larger /solver/spacing or a smaller container"
                     : largest == e.surfaceBytes()
                         ? "use a larger /surface/voxel_ratio or a larger /solver/spacing"
                         : "use a smaller /output/width and /output/height, another "
                           "/render/antialias or a smaller /render/shadow_map_size";
  throw InputError(scene.path.filename().string() + ": the run would need " + e.describe() +
                   ", more than the " + formatBytes(limit.bytes) + " this process may use (" +
                   limit.source + "); " + hint);
}

}  // namespace sluice::app
