// The memory guard (app/memory_guard.h): the estimate made from the scene alone is close to what
// the solver then allocates (Simulation::memoryBytes), to the measured peak of the surface
// reconstruction and of the renderer, a scene over the limit is refused with the estimate, the
// limit's source and a hint at the part that does not fit, and the limit follows RLIMIT_AS when
// that is the smallest.
#include <gtest/gtest.h>

#include <malloc.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <string>
#include <tuple>
#include <utility>

#include "app/memory_guard.h"
#include "app/scene.h"
#include "common/errors.h"
#include "render/gl/renderer.h"
#include "render/surface/surface.h"
#include "sim/simulation.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SLUICE_UNDER_ASAN 1
#include <sanitizer/allocator_interface.h>
#endif
#endif

namespace {

using namespace sluice::app;

#ifdef SLUICE_UNDER_ASAN
// Under AddressSanitizer the resident set holds its shadow memory, redzones and quarantine, not
// the program's: the peak is taken from the allocator instead (every malloc and new of the
// process, instrumented or not, goes through ASan's allocator and these hooks).
std::atomic<long long> gLiveBytes{0};
std::atomic<long long> gPeakBytes{0};
void onMalloc(const volatile void*, std::size_t size) {
  const long long live = gLiveBytes.fetch_add(static_cast<long long>(size)) + size;
  long long peak = gPeakBytes.load();
  while (live > peak && !gPeakBytes.compare_exchange_weak(peak, live)) {
  }
}
void onFree(const volatile void* p) {
  gLiveBytes.fetch_sub(
      static_cast<long long>(__sanitizer_get_allocated_size(const_cast<const void*>(p))));
}
#endif

/// The peak memory `fn` takes beyond what the process held before it, bytes: the resident set's
/// high-water mark (VmHWM, reset through /proc/self/clear_refs), after returning freed heap to the
/// system so that `fn` cannot hide in pages freed earlier.
double peakBytes(const std::function<void()>& fn) {
#ifdef SLUICE_UNDER_ASAN
  static const bool installed = __sanitizer_install_malloc_and_free_hooks(onMalloc, onFree) != 0;
  EXPECT_TRUE(installed);
  const long long before = gLiveBytes.load();
  gPeakBytes.store(before);
  fn();
  return static_cast<double>(gPeakBytes.load() - before);
#else
  const auto status = [](const char* key) {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
      if (line.rfind(key, 0) == 0) return std::stod(line.substr(std::strlen(key))) * 1024.0;
    ADD_FAILURE() << "no " << key << " in /proc/self/status";
    return 0.0;
  };
  malloc_trim(0);
  std::ofstream("/proc/self/clear_refs") << "5";
  const double before = status("VmRSS:");
  fn();
  return status("VmHWM:") - before;
#endif
}

/// A dam break: a cube (square) of fluid of side `fluid` in a container `length` long, 1 m high
/// and deep; `extra` is added to the top-level object (e.g. "\"surface\": {...}, ").
Scene sceneText(int dim, double length, double spacing, double fluid,
                const std::string& extra = "") {
  const std::string z = dim == 3 ? ", 1" : "";
  const std::string z0 = dim == 3 ? ", 0" : "";
  const std::string f = std::to_string(fluid);
  const std::string text = "{ " + extra + "\"dimension\": " + std::to_string(dim) +
                           ", \"container\": { \"min\": [0, 0" + z0 + "], \"max\": [" +
                           std::to_string(length) + ", 1" + z +
                           "] }, \"fluid\": [ { \"min\": [0, 0" + z0 + "], \"max\": [" + f + ", " +
                           f + (dim == 3 ? ", " + f : "") +
                           "] } ], \"solver\": { \"spacing\": " + std::to_string(spacing) + " } }";
  return parseScene(text, "m.json", "m.json");
}

// The constants are rounded-up measurements: the estimate may not fall short of the solver's own
// count by more than 10 % (the guard would let a scene through that then does not fit), nor
// exceed it by more than a factor 2.5 (it would refuse scenes that fit).
TEST(MemoryGuard, EstimateIsCloseToTheSolversAllocation) {
  struct Case {
    int dim;
    double length, spacing, fluid;
  };
  for (const Case c : {Case{3, 1, 0.02, 0.5}, Case{3, 4, 0.02, 0.5}, Case{3, 1, 0.025, 0.9},
                       Case{2, 1, 0.005, 0.5}, Case{2, 4, 0.005, 0.5}, Case{2, 1, 0.004, 0.9}}) {
    SCOPED_TRACE(std::to_string(c.dim) + "D, container " + std::to_string(c.length) + ", spacing " +
                 std::to_string(c.spacing));
    const Scene scene = sceneText(c.dim, c.length, c.spacing, c.fluid);
    const MemoryEstimate e = estimateMemory(scene);
    const auto sim = sluice::sim::Simulation::create(scene.sim);
    const double actual = static_cast<double>(sim->memoryBytes());
    EXPECT_NEAR(e.fluidParticles, static_cast<double>(sim->stats().fluidParticles), 0.5);
    EXPECT_NEAR(e.boundaryParticles, static_cast<double>(sim->stats().boundaryParticles),
                0.15 * static_cast<double>(sim->stats().boundaryParticles));
    EXPECT_GE(e.solverBytes(), 0.9 * actual) << e.describe() << " vs " << actual;
    EXPECT_LE(e.solverBytes(), 2.5 * actual) << e.describe() << " vs " << actual;
  }
}

// Obstacles are boundary particles too: their shells (boundary_layers deep) are counted, within
// the walls' 15 %, for boxes, spheres and cylinders in 2D and 3D.
TEST(MemoryGuard, ObstacleParticlesAreCounted) {
  const std::string obstacles3d =
      "\"obstacles\": [ { \"shape\": \"box\", \"min\": [1.0, 0, 0.2], \"max\": [1.4, 0.3, 0.6] }, "
      "{ \"shape\": \"sphere\", \"center\": [2.0, 0.5, 0.5], \"radius\": 0.2 }, "
      "{ \"shape\": \"cylinder\", \"center\": [3.0, 0.5, 0.5], \"radius\": 0.15, "
      "\"length\": 0.6, \"axis\": \"y\" } ], ";
  const std::string obstacles2d =
      "\"obstacles\": [ { \"shape\": \"box\", \"min\": [1.0, 0], \"max\": [1.4, 0.3] }, "
      "{ \"shape\": \"sphere\", \"center\": [2.0, 0.5], \"radius\": 0.2 } ], ";
  for (const auto& [dim, spacing, extra] :
       {std::tuple{3, 0.02, obstacles3d}, std::tuple{2, 0.005, obstacles2d}}) {
    SCOPED_TRACE(std::to_string(dim) + "D");
    const Scene bare = sceneText(dim, 4, spacing, 0.5);
    const Scene scene = sceneText(dim, 4, spacing, 0.5, extra);
    const MemoryEstimate e = estimateMemory(scene);
    const auto withObstacles = sluice::sim::Simulation::create(scene.sim);
    const auto without = sluice::sim::Simulation::create(bare.sim);
    const double actual = static_cast<double>(withObstacles->stats().boundaryParticles -
                                              without->stats().boundaryParticles);
    ASSERT_GT(actual, 1000.0);
    EXPECT_NEAR(e.obstacleParticles, actual, 0.15 * actual) << e.describe();
    EXPECT_NE(e.describe().find(" obstacle particles x 200 B"), std::string::npos) << e.describe();
    EXPECT_GE(e.solverBytes(), 0.9 * static_cast<double>(withObstacles->memoryBytes()));
  }
}

// The surface part against the measured peak of reconstructing the scene's first frame and
// rendering its mesh (the renderer already made, so that only the mesh's copies count), on
// blocks of 3 10^3 to 8 10^3 particles at voxel ratios 0.5 to 0.125, both methods. The estimate
// may fall short of the measurement by 10 % at most and exceed it by a factor 2.5 at most (the
// solver's bounds). A first reconstruction and mesh frame (OpenVDB's type registry, the shaders'
// compilation, code paged in) is made before measuring.
TEST(MemoryGuard, SurfaceEstimateTracksTheMeasuredPeak) {
  struct Case {
    double spacing, fluid, voxelRatio;
    const char* method;
  };
  sluice::render::Renderer renderer(64, 64);
  {
    const Scene warm = sceneText(3, 1, 0.05, 0.2);
    sluice::render::View view = warm.view;
    view.width = view.height = 64;
    renderer.renderMesh(sluice::surface::reconstructSurface(
                            sluice::sim::Simulation::create(warm.sim)->frame(), warm.surface),
                        view);
  }
  for (const Case c :
       {Case{0.02, 0.3, 0.25, "filter_chain"}, Case{0.02, 0.4, 0.5, "averaged_positions"},
        Case{0.025, 0.4, 0.125, "filter_chain"}}) {
    const std::string extra = "\"surface\": { \"voxel_ratio\": " + std::to_string(c.voxelRatio) +
                              ", \"method\": \"" + c.method + "\" }, ";
    const Scene scene = sceneText(3, 1, c.spacing, c.fluid, extra);
    SCOPED_TRACE(std::to_string(c.fluid / c.spacing) + "^3 particles, voxel ratio " +
                 std::to_string(c.voxelRatio) + ", " + c.method);
    const auto frame = sluice::sim::Simulation::create(scene.sim)->frame();
    sluice::render::View view = scene.view;
    view.width = view.height = 64;
    const double measured = peakBytes([&] {
      renderer.renderMesh(sluice::surface::reconstructSurface(frame, scene.surface), view);
    });
    const MemoryEstimate e = estimateMemory(scene);
    std::printf(
        "surface %.0f^3 particles, voxel ratio %g, %s: estimate %.1f MiB, measured %.1f MiB\n",
        c.fluid / c.spacing, c.voxelRatio, c.method, e.surfaceBytes() / 1048576.0,
        measured / 1048576.0);
    EXPECT_GE(e.surfaceBytes(), 0.9 * measured) << e.describe();
    EXPECT_LE(e.surfaceBytes(), 2.5 * measured) << e.describe();
  }
}

// The renderer's targets against the measured peak of making a renderer and rendering a frame,
// at 2560x1440 (large enough that the targets, 200-450 MiB, dwarf the heap's noise), FXAA, no
// anti-aliasing and 4x MSAA, shadow maps of 1024 and 4096 texels: the part that grows with the
// frame (estimate without its constant for the context) against the peak above that of a 16x16
// renderer with a 64-texel shadow map of the same mode, within 0.9 to 1.25 times. A 16x16 frame of
// each mode is rendered first (its shaders compiled, Mesa's code paged in). MSAA goes first: after
// single-sampled contexts in the same process its frame measured 72 B a pixel, in a fresh process
// (a run has one renderer) 52-53 B, as estimated. The constant itself is measured in
// docs/robustness.md (a fresh process).
TEST(MemoryGuard, RenderEstimateTracksTheMeasuredPeak) {
  struct Case {
    int width, height;
    const char* antialias;
    int shadowMap;
  };
  sluice::render::Mesh triangle;
  triangle.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  triangle.normals = {{0, 0, 1}, {0, 0, 1}, {0, 0, 1}};
  triangle.triangles = {{0, 1, 2}};
  const auto sceneOf = [](int width, int height, const std::string& antialias, int shadowMap) {
    return sceneText(3, 1, 0.05, 0.2,
                     "\"output\": { \"width\": " + std::to_string(width) +
                         ", \"height\": " + std::to_string(height) +
                         " }, \"render\": { \"antialias\": \"" + antialias +
                         "\", \"shadow_map_size\": " + std::to_string(shadowMap) + " }, ");
  };
  const auto frameBytes = [&](const Scene& scene) {
    return peakBytes([&] {
      sluice::render::Renderer renderer(scene.view.width, scene.view.height);
      renderer.renderMesh(triangle, scene.view);
    });
  };
  for (const Case c : {Case{2560, 1440, "msaa", 1024}, Case{2560, 1440, "fxaa", 1024},
                       Case{2560, 1440, "none", 4096}}) {
    const Scene scene = sceneOf(c.width, c.height, c.antialias, c.shadowMap);
    const Scene small = sceneOf(16, 16, c.antialias, 64);
    SCOPED_TRACE(std::to_string(c.width) + "x" + std::to_string(c.height) + " " + c.antialias);
    frameBytes(small);
    const double measured = frameBytes(scene) - frameBytes(small);
    const MemoryEstimate e = estimateMemory(scene), es = estimateMemory(small);
    const double estimate = e.renderBytes() - es.renderBytes();
    std::printf("render %dx%d %s, shadow map %d: estimate %.1f MiB, measured %.1f MiB\n", c.width,
                c.height, c.antialias, c.shadowMap, estimate / 1048576.0, measured / 1048576.0);
    EXPECT_GE(estimate, 0.9 * measured) << e.describe();
    EXPECT_LE(estimate, 1.25 * measured) << e.describe();
  }
}

// Scenes whose solver fits easily but whose surface or frames do not: a fine surface voxel (0.01
// spacings: 10^6 voxels per particle) and a 16384 x 16384 frame with 8x MSAA (87 B a pixel).
// Each is refused with the part that does not fit named in the hint; without that output
// (frames off, no surface export) the same scene passes.
TEST(MemoryGuard, RefusesWhenOnlyTheSurfaceOrTheFramesDoNotFit) {
  const MemoryLimit limit{4.0 * 1024 * 1024 * 1024, "test"};
  const Scene fineSurface = sceneText(3, 1, 0.02, 0.2,
                                      "\"surface\": { \"voxel_ratio\": 0.01, "
                                      "\"radius_ratio\": 1 }, ");
  const Scene hugeFrames =
      sceneText(3, 1, 0.02, 0.2,
                "\"output\": { \"width\": 16384, \"height\": 16384 }, \"render\": { "
                "\"antialias\": \"msaa\", \"samples\": 8 }, ");
  for (const auto& [scene, hint] :
       {std::pair{&fineSurface, "use a larger /surface/voxel_ratio"},
        std::pair{&hugeFrames, "use a smaller /output/width and /output/height"}}) {
    const MemoryEstimate e = estimateMemory(*scene);
    SCOPED_TRACE(e.describe());
    EXPECT_LT(e.solverBytes(), 0.01 * limit.bytes);
    EXPECT_GT(e.bytes(), limit.bytes);
    try {
      checkMemory(*scene, limit);
      ADD_FAILURE() << "not refused";
    } catch (const sluice::InputError& err) {
      EXPECT_NE(std::string(err.what()).find(hint), std::string::npos) << err.what();
    }
    // A re-render (no solver) of the same scene is refused too.
    EXPECT_THROW(checkMemory(*scene, limit, /*simulate=*/false), sluice::InputError);
  }
  const Scene noFrames = sceneText(3, 1, 0.02, 0.2,
                                   "\"surface\": { \"voxel_ratio\": 0.01, \"radius_ratio\": 1 }, "
                                   "\"output\": { \"frames\": false }, ");
  EXPECT_EQ(estimateMemory(noFrames).surfaceBytes(), 0.0);
  EXPECT_EQ(estimateMemory(noFrames).renderBytes(), 0.0);
  EXPECT_NO_THROW(checkMemory(noFrames, limit));
}

TEST(MemoryGuard, RefusesWithTheEstimateAndTheLimit) {
  const Scene scene = sceneText(3, 1, 0.02, 0.5);
  const double need = estimateMemory(scene).bytes();
  EXPECT_NO_THROW(checkMemory(scene, {need * 1.01, "test"}));
  try {
    checkMemory(scene, {need * 0.5, "RLIMIT_AS (ulimit -v)"});
    ADD_FAILURE() << "not refused";
  } catch (const sluice::InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("m.json: the run would need about ", 0), 0u) << m;
    EXPECT_NE(m.find("15625 fluid particles x 800 B"), std::string::npos) << m;
    EXPECT_NE(m.find("this process may use (RLIMIT_AS (ulimit -v))"), std::string::npos) << m;
  }
  // A huge container with a little water: the walls and the grid are what does not fit.
  const Scene box = sceneText(3, 1e5, 0.01, 0.1);
  EXPECT_GT(estimateMemory(box).boundaryParticles, 1e9);
  EXPECT_THROW(checkMemory(box, {64e9, "test"}), sluice::InputError);
}

TEST(MemoryGuard, LimitIsTheSmallestAndFollowsRlimitAs) {
  const MemoryLimit limit = memoryLimit();
  EXPECT_TRUE(std::isfinite(limit.bytes)) << "no /proc/meminfo?";
  EXPECT_GT(limit.bytes, 0.0);
  // In a child: lower RLIMIT_AS to 256 MiB above what the process already maps.
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    rlimit as{};
    getrlimit(RLIMIT_AS, &as);
    const MemoryLimit before = memoryLimit();
    const double room = 256.0 * 1024 * 1024;
    // VmSize is read by memoryLimit itself; raise the limit from the current address space.
    std::FILE* f = std::fopen("/proc/self/status", "r");
    double vm = 0;
    char line[256];
    while (f && std::fgets(line, sizeof line, f))
      if (std::sscanf(line, "VmSize: %lf kB", &vm) == 1) break;
    if (f) std::fclose(f);
    as.rlim_cur = static_cast<rlim_t>(vm * 1024 + room);
    if (setrlimit(RLIMIT_AS, &as) != 0) _exit(10);
    const MemoryLimit after = memoryLimit();
    if (after.source != "RLIMIT_AS (ulimit -v)") _exit(11);
    if (!(after.bytes > 0.5 * room && after.bytes <= room)) _exit(12);
    if (!(after.bytes < before.bytes)) _exit(13);
    _exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "10 setrlimit, 11 source, 12 bytes, 13 not smaller";
}

}  // namespace
