// Renderer benchmark at 1280x720: context + shader set-up once, then the median of N frames for a
// wavy water surface of about 1M triangles with every effect on (FXAA, refraction,
// absorption with its depth pass, water and obstacle shadow maps with PCF, glass walls, an
// obstacle), the same with 4x/2x/no MSAA instead of FXAA, and with the effects off; the particle
// view of 1M particles (3D sphere impostors and 2D discs); 2D discs; PNG writing; the vorticity
// estimate. Usage:
//   bench_render [--frames N] [--out DIR] [--only mesh|effects|particles|discs]
//   (--only effects: just the all-effects FXAA mesh frame, for A/B comparisons and profiling)
//   (DIR receives one PNG of each scene)
// Results and the machine they were measured on: docs/rendering.md.

#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <sys/resource.h>

#include "render/common/mesh.h"
#include "render/common/particle_fields.h"
#include "render/gl/png_io.h"
#include "render/gl/renderer.h"

namespace {

using Clock = std::chrono::steady_clock;
using sluice::render::Image;
using sluice::render::Mesh;
using sluice::render::View;

double seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

/// User + system CPU seconds of the whole process (every llvmpipe thread included): on a
/// loaded machine a steadier measure of the work than wall time.
double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

struct Timing {
  double median = 0.0;
  double min = 0.0;
  double cpu = 0.0;  ///< mean CPU seconds per run
};

Timing timeRuns(int runs, const std::function<void()>& body) {
  std::vector<double> t;
  const double cpu0 = cpuSeconds();
  for (int i = 0; i < runs; ++i) {
    const auto start = Clock::now();
    body();
    t.push_back(seconds(start, Clock::now()));
  }
  const double cpu = (cpuSeconds() - cpu0) / runs;
  std::sort(t.begin(), t.end());
  return {t[t.size() / 2], t.front(), cpu};
}

/// Water slab over the left 60 % of the unit tank: a wavy top (n x n quads) and a flat bottom
/// (sides left open),
/// wound counter-clockwise from outside, without normals so the renderer computes them (the
/// worst case it sees).
Mesh waterSlab(int n) {
  Mesh mesh;
  const auto height = [](float x, float z) {
    return 0.3f + 0.04f * std::sin(9.0f * x) * std::cos(7.0f * z) +
           0.02f * std::sin(23.0f * x + 5.0f * z);
  };
  for (int j = 0; j <= n; ++j) {
    for (int i = 0; i <= n; ++i) {
      const float x = 0.6f * static_cast<float>(i) / n, z = static_cast<float>(j) / n;
      mesh.vertices.emplace_back(x, height(x, z), z);
    }
  }
  const auto top = [n](int i, int j) { return static_cast<std::uint32_t>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      // Seen from +y, (i,j) -> (i,j+1) -> (i+1,j+1) is counter-clockwise (z grows towards the
      // viewer of a right-handed frame looking down).
      mesh.triangles.push_back({top(i, j), top(i, j + 1), top(i + 1, j + 1)});
      mesh.triangles.push_back({top(i, j), top(i + 1, j + 1), top(i + 1, j)});
    }
  }
  const std::uint32_t base = static_cast<std::uint32_t>(mesh.vertices.size());
  for (const Eigen::Vector3f& c : {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(0.6f, 0, 0),
                                   Eigen::Vector3f(0.6f, 0, 1), Eigen::Vector3f(0, 0, 1)}) {
    mesh.vertices.push_back(c);
  }
  mesh.triangles.push_back({base, base + 1, base + 2});
  mesh.triangles.push_back({base, base + 2, base + 3});
  return mesh;
}

View mesh3dView() {
  View view;
  view.width = 1280;
  view.height = 720;
  view.camera.position = {1.6f, 1.0f, 1.7f};
  view.camera.target = {0.5f, 0.2f, 0.5f};
  view.camera.fovYDegrees = 40.0f;
  view.containerMin = {0.0f, 0.0f, 0.0f};
  view.containerMax = {1.0f, 0.6f, 1.0f};
  return view;
}

View discView() {
  View view;
  view.width = 1280;
  view.height = 720;
  view.camera.position = {0.5f, 0.3f, 1.4f};
  view.camera.target = {0.5f, 0.3f, 0.0f};
  view.camera.fovYDegrees = 40.0f;
  view.containerMin = {0.0f, 0.0f, 0.0f};
  view.containerMax = {1.0f, 0.6f, 0.0f};
  return view;
}

std::vector<Eigen::Vector3f> discBlock(int count, float& spacing) {
  // A square-ish block of fluid filling the left of the tank, like a dam break's column.
  const int nx = static_cast<int>(std::sqrt(count * 0.5));
  const int ny = (count + nx - 1) / nx;
  spacing = 0.5f / ny;
  std::vector<Eigen::Vector3f> centres;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx && static_cast<int>(centres.size()) < count; ++i) {
      centres.emplace_back((i + 0.5f) * spacing, (j + 0.5f) * spacing, 0.0f);
    }
  }
  return centres;
}

/// n^3 particles on a lattice filling the left of the unit tank, values rising with height.
void particleBlock(int n, std::vector<Eigen::Vector3f>& centres, std::vector<float>& values,
                   float& spacing) {
  spacing = 0.5f / n;
  centres.clear();
  values.clear();
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        centres.emplace_back((i + 0.5f) * spacing, (j + 0.5f) * spacing,
                             (k + 0.5f) * 2.0f * spacing);
        values.push_back(static_cast<float>(j) / n);
      }
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 5;
  std::filesystem::path out;
  std::string only;  // "mesh", "effects", "particles" or "discs": run only that group
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--frames" && i + 1 < argc) {
      frames = std::max(1, std::atoi(argv[++i]));
    } else if (arg == "--out" && i + 1 < argc) {
      out = argv[++i];
    } else if (arg == "--only" && i + 1 < argc) {
      only = argv[++i];
    } else {
      std::fprintf(stderr,
                   "usage: bench_render [--frames N] [--out DIR] [--only "
                   "mesh|effects|particles|discs]\n");
      return 1;
    }
  }
  const char* threads = std::getenv("LP_NUM_THREADS");
  std::printf("LP_NUM_THREADS=%s, median (min) of %d runs, 1280x720\n",
              threads ? threads : "(unset)", frames);

  auto start = Clock::now();
  sluice::render::Renderer renderer(1280, 720);
  std::printf("context + shaders (once)         %8.1f ms   %s\n",
              1e3 * seconds(start, Clock::now()), renderer.rendererString().c_str());

  Image image;
  Timing t;
  if (only.empty() || only == "mesh" || only == "effects") {
    const Mesh slab = waterSlab(707);
    View all = mesh3dView();
    all.obstacles.push_back({{0.75f, 0.0f, 0.3f}, {0.9f, 0.25f, 0.45f}, {0.6f, 0.35f, 0.2f}});
    View plain = all;
    plain.look.absorption = false;
    plain.look.shadows = false;
    plain.antialias = sluice::render::AntiAlias::None;
    // llvmpipe JIT-compiles each shader variant at its first draw: the first frame pays for it.
    start = Clock::now();
    renderer.renderMesh(slab, all);
    std::printf("first mesh frame (JIT)           %8.1f ms\n", 1e3 * seconds(start, Clock::now()));
    t = timeRuns(frames, [&] { image = renderer.renderMesh(slab, all); });
    std::printf("mesh %zu tris, every effect, FXAA %8.1f ms (%.1f) cpu %.0f ms\n",
                slab.triangles.size(), 1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu);
    if (!out.empty()) sluice::render::writePng(out / "bench_mesh.png", image);
    {
      // Every triangle sent to the GL, also those that cover no pixel centre: the same bytes.
      View every = all;
      every.skipEmptyTriangles = false;
      Image full;
      renderer.renderMesh(slab, every);
      t = timeRuns(frames, [&] { full = renderer.renderMesh(slab, every); });
      std::printf("  same, every triangle drawn     %8.1f ms (%.1f) cpu %.0f ms, image %s\n",
                  1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu,
                  full.rgb == image.rgb ? "identical" : "DIFFERS");
    }
    if (only == "effects") return 0;
    for (int samples : {4, 2, 1}) {
      View fewer = all;
      fewer.antialias =
          samples > 1 ? sluice::render::AntiAlias::Msaa : sluice::render::AntiAlias::None;
      fewer.samples = samples;
      renderer.renderMesh(slab, fewer);
      t = timeRuns(frames, [&] { renderer.renderMesh(slab, fewer); });
      std::printf("mesh %zu tris, effects, %s %8.1f ms (%.1f) cpu %.0f ms\n", slab.triangles.size(),
                  samples == 4   ? "4x MSAA"
                  : samples == 2 ? "2x MSAA"
                                 : "no AA  ",
                  1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu);
    }
    renderer.renderMesh(slab, plain);
    t = timeRuns(frames, [&] { renderer.renderMesh(slab, plain); });
    std::printf("mesh %zu tris, effects off   %8.1f ms (%.1f) cpu %.0f ms\n", slab.triangles.size(),
                1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu);
    // The same pass on 1/16 of the pixels: what the per-triangle (vertex, setup) work costs alone.
    View small = plain;
    small.width = 320;
    small.height = 180;
    renderer.renderMesh(slab, small);
    t = timeRuns(frames, [&] { renderer.renderMesh(slab, small); });
    std::printf("mesh %zu tris, off, 320x180  %8.1f ms (%.1f) cpu %.0f ms\n", slab.triangles.size(),
                1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu);
    View msaaOnly = plain;
    msaaOnly.antialias = sluice::render::AntiAlias::Msaa;
    msaaOnly.samples = 4;
    renderer.renderMesh(slab, msaaOnly);
    t = timeRuns(frames, [&] { renderer.renderMesh(slab, msaaOnly); });
    std::printf("mesh %zu tris, 4x MSAA only  %8.1f ms (%.1f) cpu %.0f ms\n", slab.triangles.size(),
                1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu);

    const std::filesystem::path pngPath =
        (out.empty() ? std::filesystem::temp_directory_path() : out) / "bench_write.png";
    t = timeRuns(frames, [&] { sluice::render::writePng(pngPath, image); });
    std::printf("writePng                         %8.1f ms (%.1f) cpu %.0f ms  %ju bytes\n",
                1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu,
                static_cast<std::uintmax_t>(std::filesystem::file_size(pngPath)));
    t = timeRuns(frames, [&] { image = sluice::render::readPng(pngPath); });
    std::printf("readPng                          %8.1f ms (%.1f) cpu %.0f ms\n", 1e3 * t.median,
                1e3 * t.min, 1e3 * t.cpu);
    if (out.empty()) std::filesystem::remove(pngPath);
  }

  if (only.empty() || only == "particles") {
    std::vector<Eigen::Vector3f> centres;
    std::vector<float> values;
    float spacing = 0.0f;
    particleBlock(100, centres, values, spacing);
    sluice::render::ParticleStyle style;
    style.radius = 0.5f * spacing;
    style.label = "speed m/s";
    View view = mesh3dView();
    renderer.renderParticles(centres, values, style, view);
    t = timeRuns(frames, [&] { image = renderer.renderParticles(centres, values, style, view); });
    std::printf("particle view %zu spheres     %8.1f ms (%.1f) cpu %.0f ms\n", centres.size(),
                1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu);
    if (!out.empty()) sluice::render::writePng(out / "bench_particles.png", image);
    {
      sluice::render::ParticleStyle all = style;
      all.cullHidden = false;
      Image every;
      renderer.renderParticles(centres, values, all, view);
      t = timeRuns(frames, [&] { every = renderer.renderParticles(centres, values, all, view); });
      std::printf("  same, every sphere drawn        %8.1f ms (%.1f) cpu %.0f ms, image %s\n",
                  1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu,
                  every.rgb == image.rgb ? "identical" : "DIFFERS");
    }

    float spacing2d = 0.0f;
    const std::vector<Eigen::Vector3f> discs = discBlock(1000000, spacing2d);
    style.spheres = false;
    style.radius = 0.5f * spacing2d;
    const std::vector<float> discValues(discs.size(), 0.5f);
    renderer.renderParticles(discs, discValues, style, discView());
    t = timeRuns(frames,
                 [&] { image = renderer.renderParticles(discs, discValues, style, discView()); });
    std::printf("particle view %zu discs       %8.1f ms (%.1f) cpu %.0f ms\n", discs.size(),
                1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu);

    // Vorticity (CPU, one thread) of a 100k-particle block in rigid rotation.
    particleBlock(46, centres, values, spacing);
    std::vector<Eigen::Vector3f> velocities;
    for (const auto& c : centres)
      velocities.push_back(Eigen::Vector3f(0.0f, 0.0f, 1.0f).cross(c));
    t = timeRuns(std::min(frames, 3), [&] {
      sluice::render::vorticity(centres, velocities, {}, 1000.0 * std::pow(spacing, 3), 1000.0,
                                1.3 * spacing, 3);
    });
    std::printf("vorticity %zu particles       %8.1f ms (%.1f) cpu %.0f ms\n", centres.size(),
                1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu);
  }

  if (only.empty() || only == "discs") {
    for (int count : {10000, 100000}) {
      float spacing = 0.0f;
      const std::vector<Eigen::Vector3f> centres = discBlock(count, spacing);
      const View view = discView();
      renderer.renderDiscs(centres, 0.5f * spacing, view);
      t = timeRuns(frames, [&] { image = renderer.renderDiscs(centres, 0.5f * spacing, view); });
      std::printf("discs %6d                     %8.1f ms (%.1f) cpu %.0f ms\n", count,
                  1e3 * t.median, 1e3 * t.min, 1e3 * t.cpu);
      if (!out.empty()) {
        sluice::render::writePng(out / ("bench_discs_" + std::to_string(count) + ".png"), image);
      }
    }
  }
  return 0;
}
