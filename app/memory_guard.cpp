#include "app/memory_guard.h"

#include <sys/resource.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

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
  std::snprintf(text, sizeof text,
                "about %s (%.10g fluid particles x %.0f B + %.10g boundary particles x %.0f B + "
                "neighbour grid %.10g cells x %.0f B)",
                formatBytes(bytes()).c_str(), std::round(fluidParticles), bytesPerFluid,
                std::round(boundaryParticles), bytesPerBoundary, gridCells, bytesPerCell);
  return text;
}

MemoryEstimate estimateMemory(const Scene& scene) {
  const sim::SimParams& p = scene.sim;
  const int dim = p.dimension;
  MemoryEstimate e;
  e.bytesPerFluid = dim == 3 ? kBytesPerFluid3d : kBytesPerFluid2d;
  e.bytesPerBoundary = kBytesPerBoundary;
  e.bytesPerCell = kBytesPerCell;
  for (const auto& block : p.fluid) {
    double count = 1.0;
    for (int d = 0; d < dim; ++d)
      count *= std::floor((block.box.max[d] - block.box.min[d]) / p.spacing + 1e-9);
    e.fluidParticles += count;
  }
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

void checkMemory(const Scene& scene, const MemoryLimit& limit) {
  const MemoryEstimate e = estimateMemory(scene);
  if (!(e.bytes() <= limit.bytes)) {
    throw InputError(scene.path.filename().string() + ": the solver would need " + e.describe() +
                     ", more than the " + formatBytes(limit.bytes) + " this process may use (" +
                     limit.source + "); use a larger /solver/spacing or a smaller container");
  }
}

}  // namespace sluice::app
