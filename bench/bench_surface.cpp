// Surface reconstruction benchmark: time per frame (median of N runs, with the raster / smooth /
// mesh split) for a settled block and a splash-like random cloud of 25k, 100k and 1M particles,
// default SurfaceParams unless overridden. Usage: bench_surface [--runs N] [--max-particles N]
// [--threads N] [--smooth N] [--voxel-ratio R] [--adaptivity A] [--raster tagged|all|both]
// [--method filter_chain|averaged_positions|both]. Each scene runs for every chosen raster mode
// and smoothing method; "tag" is the tagging time (included in median_s).
// Results and the machine they were measured on: docs/surface.md.

#include <sys/resource.h>
#include <tbb/global_control.h>

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "render/surface/surface.h"

namespace {

using sluice::sim::ParticleFrame;
using sluice::surface::SurfaceStats;

/// A settled block: nx x ny x nz particles on the cubic lattice of spacing dp (a tank at rest,
/// or the dam-break column of the default scene).
ParticleFrame block(int nx, int ny, int nz, double dp) {
  ParticleFrame f;
  f.spacing = dp;
  f.positions.reserve(static_cast<std::size_t>(nx) * ny * nz);
  for (int i = 0; i < nx; ++i) {
    for (int j = 0; j < ny; ++j) {
      for (int k = 0; k < nz; ++k) {
        f.positions.emplace_back((i + 0.5) * dp, (j + 0.5) * dp, (k + 0.5) * dp);
      }
    }
  }
  return f;
}

/// Splash: half the particles settled in a layer, half thrown uniformly at random into the
/// space above it at a mean spacing of 1.5 dp: sheets, clumps and isolated drops.
ParticleFrame splash(std::size_t n, double dp) {
  const std::size_t settled = n / 2;
  const int side = static_cast<int>(std::cbrt(settled / 0.25));  // layer side x 0.25 side x side
  ParticleFrame f = block(side, static_cast<int>(settled / (double(side) * side)), side, dp);
  const std::size_t thrown = n - f.size();
  const double volume = thrown * std::pow(1.5 * dp, 3);
  const double height = volume / (side * dp * side * dp);
  const double base = (settled / (double(side) * side)) * dp;
  std::mt19937 rng(2026);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t i = 0; i < thrown; ++i) {
    f.positions.emplace_back(u(rng) * side * dp, base + u(rng) * height, u(rng) * side * dp);
  }
  return f;
}

/// Process CPU time (user + system, all threads), s: the machine is shared, so wall times are
/// noisy and CPU seconds are the figure to compare between builds.
double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct Result {
  double median = 0.0;
  double cpu = 0.0;    // CPU seconds of the median run
  SurfaceStats stats;  // of the median run
};

sluice::surface::SurfaceParams gParams;  // set once in main from the command line

Result timeRuns(const ParticleFrame& frame, int runs) {
  struct Run {
    double wall, cpu;
    SurfaceStats stats;
  };
  std::vector<Run> all;
  for (int i = 0; i < runs; ++i) {
    SurfaceStats stats;
    const double cpu0 = cpuSeconds();
    const auto start = std::chrono::steady_clock::now();
    const auto mesh = sluice::surface::reconstructSurface(frame, gParams, &stats);
    const double t =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    all.push_back({t, cpuSeconds() - cpu0, stats});
  }
  std::sort(all.begin(), all.end(), [](const Run& a, const Run& b) { return a.wall < b.wall; });
  const Run& m = all[all.size() / 2];
  return {m.wall, m.cpu, m.stats};
}

std::vector<bool> gRasterModes{true};  // taggedRaster values to run
std::vector<sluice::surface::SmoothMethod> gMethods{sluice::surface::SmoothMethod::FilterChain};

void report(const char* name, const ParticleFrame& frame, int runs) {
  for (const bool tagged : gRasterModes) {
    for (const auto method : gMethods) {
      gParams.taggedRaster = tagged;
      gParams.method = method;
      const Result r = timeRuns(frame, runs);
      const char* m = method == sluice::surface::SmoothMethod::FilterChain ? "chain" : "averaged";
      std::printf(
          "%-8s %-6s %-8s %9zu %4d %8.3f %7.3f %6.3f %7.3f %7.3f %6.3f %9zu %10zu %9zu %5zu\n",
          name, tagged ? "tagged" : "all", m, frame.size(), runs, r.median, r.cpu,
          r.stats.tagSeconds, r.stats.rasterSeconds, r.stats.smoothSeconds, r.stats.meshSeconds,
          r.stats.triangles, r.stats.activeVoxels, r.stats.particlesTagged,
          r.stats.particlesDropped);
      std::fflush(stdout);
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 5;
  std::size_t maxParticles = 1000000;
  int threads = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--runs")) runs = std::max(1, std::atoi(argv[i + 1]));
    if (!std::strcmp(argv[i], "--max-particles")) maxParticles = std::strtoull(argv[i + 1], 0, 10);
    if (!std::strcmp(argv[i], "--threads")) threads = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--smooth")) gParams.smoothIterations = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--voxel-ratio")) gParams.voxelRatio = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--adaptivity")) gParams.adaptivity = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--raster")) {
      const std::string v = argv[i + 1];
      gRasterModes = v == "all"    ? std::vector<bool>{false}
                     : v == "both" ? std::vector<bool>{true, false}
                                   : std::vector<bool>{true};
    }
    if (!std::strcmp(argv[i], "--method")) {
      using sluice::surface::SmoothMethod;
      const std::string v = argv[i + 1];
      gMethods = v == "averaged_positions" ? std::vector{SmoothMethod::AveragedPositions}
                 : v == "both"
                     ? std::vector{SmoothMethod::FilterChain, SmoothMethod::AveragedPositions}
                     : std::vector{SmoothMethod::FilterChain};
    }
  }
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0) {
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                  threads);
  }
  const double dp = 0.01;
  std::printf("%-8s %-6s %-8s %9s %4s %8s %7s %6s %7s %7s %6s %9s %10s %9s %5s\n", "scene",
              "raster", "method", "particles", "runs", "median_s", "cpu_s", "tag", "raster",
              "smooth", "mesh", "triangles", "voxels", "tagged", "drop");
  // 25k: the default scene's column (20 x 40 x 30 at dp = 0.01 m); 100k: a settled layer in its
  // 0.8 x 0.3 m tank; 1M: a layer of 200 x 50 x 100.
  const struct { int nx, ny, nz; } blocks[] = {{20, 40, 30}, {80, 42, 30}, {200, 50, 100}};
  const std::size_t clouds[] = {25000, 100000, 1000000};
  for (int i = 0; i < 3; ++i) {
    const auto& b = blocks[i];
    if (std::size_t(b.nx) * b.ny * b.nz > maxParticles) break;
    const int n = clouds[i] >= 1000000 ? std::max(1, runs / 3) : runs;
    report("block", block(b.nx, b.ny, b.nz, dp), n);
    report("splash", splash(clouds[i], dp), n);
  }
  return 0;
}
