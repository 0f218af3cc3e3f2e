// Mesher benchmark: Sluice's own mesher (render/surface/mesher.h) against
// openvdb::tools::volumeToMesh (adaptivity 0) with the vertex normals Sluice adds to its mesh, on
// level sets written by `bench_surface --vdb-dir DIR` (the bench frames' fields, just before
// meshing). Wall s per mesh, the median of --runs, on --threads threads; the own mesher's steps;
// the largest angle between Sluice's vertex normals and OpenVDB's BoxSampler gradient at
// volumeToMesh's points.
// Usage: bench_mesher [--runs N] [--threads N] FILE.vdb ... Results: docs/benchmarks.md.

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "render/surface/mesher.h"

namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 5, threads = 2;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) {
      runs = std::max(1, std::atoi(argv[++i]));
    } else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) {
      threads = std::max(1, std::atoi(argv[++i]));
    } else {
      files.emplace_back(argv[i]);
    }
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: bench_mesher [--runs N] [--threads N] FILE.vdb ...\n");
    return 2;
  }
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism, threads);
  openvdb::initialize();
  std::printf("%-40s %4s %9s %9s %8s %8s | %6s %6s %6s %6s %6s %7s %6s\n", "file", "runs",
              "vertices", "triangles", "openvdb", "sluice", "list", "count", "alloc", "build",
              "split", "ambig", "splitf");
  for (const auto& path : files) {
    openvdb::io::File file(path);
    file.open();
    const auto grid = openvdb::gridPtrCast<openvdb::FloatGrid>(file.readGrid("surface"));
    file.close();
    if (!grid) {
      std::fprintf(stderr, "%s: no float grid named surface\n", path.c_str());
      return 1;
    }
    std::vector<double> vdb, own;
    std::vector<std::vector<double>> steps(5);
    sluice::render::Mesh mesh;
    sluice::surface::detail::MesherStats stats;
    std::size_t vdbTriangles = 0;
    double worstAngle = 0.0;  // degrees between vertexNormals and OpenVDB's BoxSampler gradient
    for (int r = 0; r < runs; ++r) {
      {
        // volumeToMesh and the normals, as Sluice's OpenVDB path builds its mesh.
        const auto t0 = std::chrono::steady_clock::now();
        std::vector<openvdb::Vec3s> points;
        std::vector<openvdb::Vec3I> tris;
        std::vector<openvdb::Vec4I> quads;
        openvdb::tools::volumeToMesh(*grid, points, tris, quads, 0.0, 0.0);
        std::vector<Eigen::Vector3f> normals(points.size());
        sluice::surface::detail::vertexNormals(*grid, points, normals);
        vdb.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        vdbTriangles = tris.size() + 2 * quads.size();
        if (r == 0) {
          auto acc = grid->getConstAccessor();
          for (std::size_t i = 0; i < points.size(); ++i) {
            const openvdb::Vec3d p = grid->transform().worldToIndex(openvdb::Vec3d(points[i]));
            openvdb::Vec3d g;
            for (int a = 0; a < 3; ++a) {
              openvdb::Vec3d e(0.0);
              e[a] = 0.5;
              g[a] = openvdb::tools::BoxSampler::sample(acc, p + e) -
                     openvdb::tools::BoxSampler::sample(acc, p - e);
            }
            if (g.length() == 0.0 || normals[i].isZero()) continue;
            g.normalize();
            const double c =
                std::clamp(g.x() * normals[i].x() + g.y() * normals[i].y() + g.z() * normals[i].z(),
                           -1.0, 1.0);
            worstAngle = std::max(worstAngle, std::acos(c) * 180.0 / M_PI);
          }
        }
      }
      const auto t0 = std::chrono::steady_clock::now();
      sluice::surface::detail::meshZeroCrossing(*grid, mesh, &stats);
      own.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      for (int s = 0; s < 5; ++s)
        steps[s].push_back(stats.seconds[s]);
    }
    std::printf("%-40s %4d %9zu %9zu %8.3f %8.3f | %6.3f %6.3f %6.3f %6.3f %6.3f %7zu %6zu\n",
                std::filesystem::path(path).filename().c_str(), runs, mesh.vertices.size(),
                mesh.triangles.size(), median(vdb), median(own), median(steps[0]), median(steps[1]),
                median(steps[2]), median(steps[3]), median(steps[4]), stats.ambiguousCells,
                stats.splitFaces);
    std::printf(
        "  volumeToMesh: %zu triangles; vertex normals within %.2g degrees of BoxSampler's\n",
        vdbTriangles, worstAngle);
    std::fflush(stdout);
  }
  return 0;
}
