// Surface reconstruction benchmark: time per frame (median of N runs, with the tag / raster /
// smooth / mesh split) for three scenes at 25k, 100k and 1M particles, default SurfaceParams
// unless overridden:
//   block   a settled tank (particles on a cubic lattice);
//   dambreak a real dam-break splash: the 3D DFSPH dam break of scenes/dam_break_3d_dfsph.json at
//           the spacing that gives the particle count, simulated by this program to
//           --dam-break-time (default 0.5 s: the run-up at the far wall, its sheet and spray) and
//           cached as a Sluice frame file under --cache-dir (default: bench_cache/ in the build
//           directory), so only the first run pays for the simulation;
//   dambreak_1m  the same dam break at 2.88 mm, 990,288 particles: a real ~1M splash. Opt-in (not
//           in the default --scenes): generating it costs about 3,200 CPU s (34 min wall at two
//           threads, measured in session 8; run it once,
//           at low priority: nice -n 19); cached like the others.
//   dambreak_refined  the 98k dam-break frame (dp 6.2 mm) with every particle replaced by the 8
//           particles of a 2 x 2 x 2 lattice of spacing dp/2 centred on it (786,320 particles at
//           3.1 mm): the geometry of the real splash at close to 1M particles, without a 1M DFSPH
//           run (about 3,000 CPU s); its spray is the 98k run's, only finer sampled. Run with the
//           1M cases, when the 98k frame is cached.
//   cloud   a stress case harsher than any dam break: half a settled layer, half thrown uniformly
//           at random above it at a mean spacing of 1.5 dp (a foam of overlapping spheres).
// Usage: bench_surface [--runs N] [--max-particles N] [--threads N] [--smooth N]
// [--voxel-ratio R] [--adaptivity A] [--mesher sluice|openvdb] [--raster tagged|all|both]
// [--method filter_chain|averaged_positions|both]
// [--scenes block,dambreak,dambreak_refined,cloud (default; also dambreak_1m)]
// [--cache-dir DIR] [--dam-break-time T] [--no-generate] [--ply-dir DIR] [--vdb-dir DIR].
// --ply-dir writes the mesh of every case (its last run) as
// DIR/<scene>_<particles>_<raster>_<method>.ply, for comparing the meshes of two builds
// (docs/benchmarks.md, "Session 7"); --vdb-dir the level set of every case likewise as .vdb
// (bench_mesher's input; one more reconstruction each); neither is timed. Each scene runs for every
// chosen raster mode and smoothing method; "tag" is the tagging time (included in median_s).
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
#include <filesystem>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "app/cache.h"
#include "app/output.h"
#include "render/surface/surface.h"
#include "sim/simulation.h"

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

/// The stress cloud: half the particles settled in a layer, half thrown uniformly at random into
/// the space above it at a mean spacing of 1.5 dp: a foam of overlapping spheres, clumps and a
/// few isolated drops, harsher than any dam break.
ParticleFrame cloud(std::size_t n, double dp) {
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

/// Options of the dam-break scene (set in main).
struct DamBreakOptions {
  std::filesystem::path cacheDir;
  double time = 0.5;  ///< s
  bool generate = true;
  int threads = 2;
};

/// The 3D dam break of scenes/dam_break_3d_dfsph.json (0.2 x 0.4 x 0.3 m column in a
/// 0.8 x 0.5 x 0.3 m open tank, DFSPH, h = dp, XSPH 0.01, CFL 0.4, density error bound 0.05 %)
/// at spacing dp, as it is at o.time: read from the cache, or simulated and cached. nullopt when
/// it is not cached and generation is off.
std::optional<ParticleFrame> damBreak(double dp, const DamBreakOptions& o) {
  char name[96];
  std::snprintf(name, sizeof name, "dam_break_3d_dfsph_dp%.2fmm_t%.3fs.slc", dp * 1e3, o.time);
  const std::filesystem::path path = o.cacheDir / name;
  if (std::filesystem::exists(path)) {
    return sluice::app::frameFromArrays(sluice::app::readCacheFile(path).arrays, path.string());
  }
  if (!o.generate) return std::nullopt;
  sluice::sim::SimParams p;
  p.dimension = 3;
  p.method = sluice::sim::SolverMethod::Dfsph;
  p.smoothingRatio = 1.0;
  p.cfl = 0.4;
  p.viscosity = sluice::sim::ViscosityType::Xsph;
  p.xsphEpsilon = 0.01;
  p.boundaryLayers = 2;
  p.dfsph.maxDensityError = 0.0005;
  p.dfsph.maxDivergenceError = 0.001;
  p.dfsph.maxIterations = 100;
  p.dfsph.maxTimeStep = 0.005;
  p.threads = o.threads;
  p.spacing = dp;
  p.endTime = o.time;
  p.container = sluice::sim::Box{{0, 0, 0}, {0.8, 0.5, 0.3}};
  p.fluid.push_back({sluice::sim::Box{{0, 0, 0}, {0.2, 0.4, 0.3}}, Eigen::Vector3d::Zero()});
  const auto sim = sluice::sim::Simulation::create(p);
  std::fprintf(stderr, "dambreak: simulating %zu particles (dp %.2f mm) to %.3f s for %s\n",
               sim->stats().fluidParticles, dp * 1e3, o.time, path.string().c_str());
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = cpuSeconds();
  sim->advanceTo(o.time);
  std::fprintf(stderr, "dambreak: %llu steps, %.0f s wall, %.0f CPU s\n",
               static_cast<unsigned long long>(sim->stats().steps),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
               cpuSeconds() - cpu0);
  ParticleFrame f = sim->frame();
  std::filesystem::create_directories(o.cacheDir);
  sluice::app::writeFileAtomic(path, sluice::app::encodeCacheFile(sluice::app::CacheKind::Frame,
                                                                  sluice::app::frameArrays(f, 0)));
  return f;
}

/// `f` with every particle replaced by the 8 particles of a 2 x 2 x 2 lattice of spacing
/// f.spacing / 2 centred on it (the same fluid volume, sampled twice as finely).
ParticleFrame refined(const ParticleFrame& f) {
  ParticleFrame r;
  r.spacing = 0.5 * f.spacing;
  r.container = f.container;
  r.time = f.time;
  r.positions.reserve(8 * f.size());
  const float q = static_cast<float>(0.25 * f.spacing);
  for (const auto& p : f.positions)
    for (int i = 0; i < 8; ++i)
      r.positions.push_back(p +
                            q * Eigen::Vector3f(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1));
  return r;
}

struct Result {
  double median = 0.0;
  double cpu = 0.0;           // CPU seconds of the median run
  SurfaceStats stats;         // of the median run
  sluice::render::Mesh mesh;  // of the last run
};

sluice::surface::SurfaceParams gParams;  // set once in main from the command line

Result timeRuns(const ParticleFrame& frame, int runs) {
  struct Run {
    double wall, cpu;
    SurfaceStats stats;
  };
  std::vector<Run> all;
  sluice::render::Mesh mesh;
  for (int i = 0; i < runs; ++i) {
    SurfaceStats stats;
    const double cpu0 = cpuSeconds();
    const auto start = std::chrono::steady_clock::now();
    mesh = sluice::surface::reconstructSurface(frame, gParams, &stats);
    const double t =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    all.push_back({t, cpuSeconds() - cpu0, stats});
  }
  std::sort(all.begin(), all.end(), [](const Run& a, const Run& b) { return a.wall < b.wall; });
  const Run& m = all[all.size() / 2];
  return {m.wall, m.cpu, m.stats, std::move(mesh)};
}

std::vector<bool> gRasterModes{true};  // taggedRaster values to run
std::filesystem::path gPlyDir;         // --ply-dir: where to write the meshes (empty: nowhere)
std::filesystem::path gVdbDir;         // --vdb-dir: where to write the level sets (empty: nowhere)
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
      if (!gPlyDir.empty()) {
        std::filesystem::create_directories(gPlyDir);
        sluice::surface::writePly(
            gPlyDir / (std::string(name) + "_" + std::to_string(frame.size()) + "_" +
                       (tagged ? "tagged" : "all") + "_" + m + ".ply"),
            r.mesh);
      }
      if (!gVdbDir.empty()) {
        // One more reconstruction, untimed, for its level set (bench_mesher's input).
        std::filesystem::create_directories(gVdbDir);
        sluice::surface::reconstructSurface(
            frame, gParams, nullptr,
            gVdbDir / (std::string(name) + "_" + std::to_string(frame.size()) + "_" +
                       (tagged ? "tagged" : "all") + "_" + m + ".vdb"));
      }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 5;
  std::size_t maxParticles = 1000000;
  int threads = 0;
  std::string scenes = "block,dambreak,dambreak_refined,cloud";
  DamBreakOptions dam;
#ifdef SLUICE_BENCH_CACHE_DIR
  dam.cacheDir = SLUICE_BENCH_CACHE_DIR;
#else
  dam.cacheDir = "bench_cache";
#endif
  for (int i = 1; i < argc; ++i) {
    const bool hasValue = i + 1 < argc;
    if (!std::strcmp(argv[i], "--no-generate")) {
      dam.generate = false;
      continue;
    }
    if (!hasValue) break;
    if (!std::strcmp(argv[i], "--runs")) runs = std::max(1, std::atoi(argv[i + 1]));
    if (!std::strcmp(argv[i], "--max-particles")) maxParticles = std::strtoull(argv[i + 1], 0, 10);
    if (!std::strcmp(argv[i], "--threads")) threads = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--smooth")) gParams.smoothIterations = std::atoi(argv[i + 1]);
    if (!std::strcmp(argv[i], "--voxel-ratio")) gParams.voxelRatio = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--adaptivity")) gParams.adaptivity = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--mesher")) {
      gParams.mesher = !std::strcmp(argv[i + 1], "openvdb") ? sluice::surface::Mesher::OpenVdb
                                                            : sluice::surface::Mesher::Sluice;
    }
    if (!std::strcmp(argv[i], "--scenes")) scenes = argv[i + 1];
    if (!std::strcmp(argv[i], "--cache-dir")) dam.cacheDir = argv[i + 1];
    if (!std::strcmp(argv[i], "--dam-break-time")) dam.time = std::atof(argv[i + 1]);
    if (!std::strcmp(argv[i], "--ply-dir")) gPlyDir = argv[i + 1];
    if (!std::strcmp(argv[i], "--vdb-dir")) gVdbDir = argv[i + 1];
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
    ++i;
  }
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0) {
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                  threads);
    dam.threads = threads;
  }
  const std::string list = std::string(",").append(scenes).append(",");
  const auto wanted = [&](const char* scene) {
    return list.find(std::string(",").append(scene).append(",")) != std::string::npos;
  };
  const double dp = 0.01;
  std::printf("%-8s %-6s %-8s %9s %4s %8s %7s %6s %7s %7s %6s %9s %10s %9s %5s\n", "scene",
              "raster", "method", "particles", "runs", "median_s", "cpu_s", "tag", "raster",
              "smooth", "mesh", "triangles", "voxels", "tagged", "drop");
  // 25k: the default scene's column (20 x 40 x 30 at dp = 0.01 m); 100k: a settled layer in its
  // 0.8 x 0.3 m tank; 1M: a layer of 200 x 50 x 100. The dam break at the spacing that puts
  // about as many particles into its 0.2 x 0.4 x 0.3 m column (24,000 / 98,304 / 1,000,000 at
  // 10 / 6.2 / 2.88 mm).
  const struct { int nx, ny, nz; } blocks[] = {{20, 40, 30}, {80, 42, 30}, {200, 50, 100}};
  const std::size_t clouds[] = {25000, 100000, 1000000};
  const double damSpacings[] = {0.01, 0.0062, 0.00288};
  for (int i = 0; i < 3; ++i) {
    const auto& b = blocks[i];
    if (std::size_t(b.nx) * b.ny * b.nz > maxParticles) break;
    const int n = clouds[i] >= 1000000 ? std::max(1, runs / 3) : runs;
    if (wanted("block")) report("block", block(b.nx, b.ny, b.nz, dp), n);
    // The real ~1M dam break (about 3,200 CPU s of DFSPH to generate) only when asked for
    // by name: the default run stays minutes long.
    if (i < 2 ? wanted("dambreak") : wanted("dambreak_1m")) {
      if (const auto frame = damBreak(damSpacings[i], dam)) {
        report(i < 2 ? "dambreak" : "dambreak_1m", *frame, n);
      } else {
        std::fprintf(stderr, "dambreak: dp %.2f mm not cached in %s (--no-generate)\n",
                     damSpacings[i] * 1e3, dam.cacheDir.string().c_str());
      }
    }
    if (i == 2 && wanted("dambreak_refined")) {
      if (const auto frame = damBreak(
              damSpacings[1], DamBreakOptions{dam.cacheDir, dam.time, false, dam.threads})) {
        report("dbrefine", refined(*frame), n);
      } else {
        std::fprintf(stderr, "dambreak_refined: the dp %.2f mm frame is not cached in %s\n",
                     damSpacings[1] * 1e3, dam.cacheDir.string().c_str());
      }
    }
    if (wanted("cloud")) report("cloud", cloud(clouds[i], dp), n);
  }
  return 0;
}
