// Surface reconstruction: geometry with known answers, mesh topology, winding, determinism and
// parameter validation. Includes only surface.h (OpenVDB stays inside the library).

#include <gtest/gtest.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <numbers>
#include <random>
#include <utility>

#include "common/errors.h"
#include "render/surface/surface.h"

namespace sluice::surface {
namespace {

constexpr double kSpacing = 0.01;  // m

/// Lattice points (spacing dp) strictly inside a ball of radius R around centre.
sim::ParticleFrame latticeBall(const Eigen::Vector3d& centre, double radius) {
  sim::ParticleFrame f;
  f.spacing = kSpacing;
  const int n = static_cast<int>(radius / kSpacing) + 1;
  for (int i = -n; i <= n; ++i) {
    for (int j = -n; j <= n; ++j) {
      for (int k = -n; k <= n; ++k) {
        const Eigen::Vector3d offset = kSpacing * Eigen::Vector3d(i, j, k);
        if (offset.norm() < radius) f.positions.push_back((centre + offset).cast<float>());
      }
    }
  }
  return f;
}

/// A block of n^3 particles at cell centres (i + 1/2) dp: the fluid fills [0, n dp]^3.
sim::ParticleFrame latticeBlock(int n) {
  sim::ParticleFrame f;
  f.spacing = kSpacing;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      for (int k = 0; k < n; ++k) {
        f.positions.emplace_back((i + 0.5) * kSpacing, (j + 0.5) * kSpacing, (k + 0.5) * kSpacing);
      }
    }
  }
  return f;
}

/// A settled layer plus a cloud of random drops and clumps above it (splash-like).
sim::ParticleFrame splash(std::size_t drops) {
  sim::ParticleFrame f = latticeBlock(10);
  std::mt19937 rng(1234);
  std::uniform_real_distribution<float> u(0.0f, 0.2f);
  for (std::size_t i = 0; i < drops; ++i)
    f.positions.emplace_back(u(rng), 0.12f + u(rng), u(rng));
  return f;
}

double signedVolume(const render::Mesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d a = m.vertices[t[0]].cast<double>();
    const Eigen::Vector3d b = m.vertices[t[1]].cast<double>();
    const Eigen::Vector3d c = m.vertices[t[2]].cast<double>();
    v += a.dot(b.cross(c)) / 6.0;  // divergence theorem, positive for CCW-outward winding
  }
  return v;
}

/// Closed and consistently oriented: every directed edge appears once and its reverse once, so
/// every undirected edge is shared by exactly two triangles that traverse it oppositely.
::testing::AssertionResult isClosedAndOriented(const render::Mesh& m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : m.triangles) {
    for (int e = 0; e < 3; ++e)
      ++directed[{t[e], t[(e + 1) % 3]}];
  }
  for (const auto& [edge, count] : directed) {
    if (count != 1) {
      return ::testing::AssertionFailure() << "directed edge " << edge.first << "->" << edge.second
                                           << " used " << count << " times";
    }
    if (!directed.count({edge.second, edge.first})) {
      return ::testing::AssertionFailure()
             << "edge " << edge.first << "-" << edge.second << " has one triangle only";
    }
  }
  return ::testing::AssertionSuccess();
}

bool identical(const render::Mesh& a, const render::Mesh& b) {
  auto same = [](const auto& x, const auto& y) {
    using T = typename std::decay_t<decltype(x)>::value_type;
    return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(T)) == 0;
  };
  return same(a.vertices, b.vertices) && same(a.normals, b.normals) &&
         same(a.triangles, b.triangles);
}

// Expected radius. Each particle stands for a cube of fluid of side dp, so N lattice points hold
// N dp^3 of fluid. The reconstruction erodes the union of spheres by h(r) - dp/2, where h(r) is
// the mean height of the spheres' union over a flat lattice face, which puts a flat face exactly
// at the fluid's face (see docs/surface.md); on a sphere of radius R >> dp the same local argument
// holds, so the surface should sit at the volume-equivalent radius R_eq = (3 N / (4 pi))^(1/3) dp,
// every vertex within one voxel of it (the faceted lattice and dual contouring move individual
// vertices by a fraction of a voxel; curvature flow shrinks a sphere of 8 dp by ~0.01 dp).
TEST(Surface, LatticeSphereLiesAtVolumeEquivalentRadius) {
  const Eigen::Vector3d centre(0.1234, -0.0567, 0.0321);  // off the voxel grid on purpose
  const sim::ParticleFrame frame = latticeBall(centre, 8.0 * kSpacing);
  const SurfaceParams params;
  SurfaceStats stats;
  const render::Mesh mesh = reconstructSurface(frame, params, &stats);
  ASSERT_FALSE(mesh.empty());
  EXPECT_EQ(stats.particlesRasterized, frame.size());
  EXPECT_EQ(stats.particlesDropped, 0u);
  EXPECT_EQ(stats.triangles, mesh.triangles.size());
  EXPECT_GT(stats.activeVoxels, 0u);

  const double voxel = params.voxelRatio * kSpacing;
  const double expected = std::cbrt(3.0 * frame.size() / (4.0 * std::numbers::pi)) * kSpacing;
  double sum = 0.0;
  for (const auto& v : mesh.vertices) {
    const double r = (v.cast<double>() - centre).norm();
    EXPECT_NEAR(r, expected, voxel);
    sum += r;
  }
  // The mean is much tighter than any single vertex: half a voxel.
  EXPECT_NEAR(sum / mesh.vertices.size(), expected, 0.5 * voxel);
}

TEST(Surface, SphereNormalsAreUnitAndPointOutOfTheFluid) {
  const Eigen::Vector3d centre(0.02, 0.03, -0.01);
  const render::Mesh mesh = reconstructSurface(latticeBall(centre, 8.0 * kSpacing), {});
  ASSERT_FALSE(mesh.empty());
  ASSERT_EQ(mesh.normals.size(), mesh.vertices.size());
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d n = mesh.normals[i].cast<double>();
    const Eigen::Vector3d radial = (mesh.vertices[i].cast<double>() - centre).normalized();
    EXPECT_NEAR(n.norm(), 1.0, 1e-4);
    // Outward and close to radial: within about 37 degrees on a smoothed lattice sphere.
    EXPECT_GT(n.dot(radial), 0.8) << "vertex " << i;
  }
}

// Tolerance 3%. The flat faces land on the fluid's faces (checked below to a quarter voxel), so
// what is lost is at the 12 edges and 8 corners, which curvature flow rounds with a radius of
// about one spacing: a loss ~ 12 n (1 - pi/4) dp^3 against n^3 dp^3, 1.6% measured for n = 16
// and shrinking as 1/n^2 for larger blocks.
TEST(Surface, BlockIsWatertightCcwOutwardAndKeepsItsVolume) {
  constexpr int kN = 16;
  const sim::ParticleFrame frame = latticeBlock(kN);
  const SurfaceParams params;
  const render::Mesh mesh = reconstructSurface(frame, params);
  ASSERT_FALSE(mesh.empty());
  EXPECT_TRUE(isClosedAndOriented(mesh));

  const double fluidVolume = frame.size() * std::pow(kSpacing, 3);
  const double volume = signedVolume(mesh);
  EXPECT_GT(volume, 0.0) << "triangles are wound clockwise seen from outside";
  EXPECT_NEAR(volume / fluidVolume, 1.0, 0.03);

  // Each triangle's CCW normal agrees with its vertices' (outward) normals.
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f& a = mesh.vertices[t[0]];
    const Eigen::Vector3f face = (mesh.vertices[t[1]] - a).cross(mesh.vertices[t[2]] - a);
    const Eigen::Vector3f vertexSum = mesh.normals[t[0]] + mesh.normals[t[1]] + mesh.normals[t[2]];
    ASSERT_GT(face.dot(vertexSum), 0.0f);
  }

  // The middle of the top face is flat and at the fluid's face y = n dp.
  const double voxel = params.voxelRatio * kSpacing;
  const double half = 0.5 * kN * kSpacing;
  int onTop = 0;
  for (const auto& v : mesh.vertices) {
    if (std::abs(v.x() - half) < 0.5 * half && std::abs(v.z() - half) < 0.5 * half &&
        v.y() > half) {
      EXPECT_NEAR(v.y(), kN * kSpacing, 0.25 * voxel);
      ++onTop;
    }
  }
  EXPECT_GT(onTop, 50);
}

TEST(Surface, IsolatedDropSurvivesSmoothing) {
  sim::ParticleFrame frame;
  frame.spacing = kSpacing;
  frame.positions.emplace_back(0.3f, 0.2f, 0.1f);
  frame.positions.emplace_back(0.3f + 4 * kSpacing, 0.2f, 0.1f);  // a second drop, not merged
  const render::Mesh mesh = reconstructSurface(frame, {});
  ASSERT_FALSE(mesh.empty());
  EXPECT_TRUE(isClosedAndOriented(mesh));
  EXPECT_GT(signedVolume(mesh), 0.0);
  int nearMidplane = 0;
  for (const auto& v : mesh.vertices) {
    if (std::abs(v.x() - (0.3f + 2 * kSpacing)) < 0.5 * kSpacing) ++nearMidplane;
  }
  EXPECT_EQ(nearMidplane, 0) << "two drops four spacings apart were bridged";
}

TEST(Surface, SprayDropsAreOwnSpheresOfTheirVolumeForBothMethods) {
  // 125 particles 5 dp apart (jittered off the voxel grid): no two closer than the isolation
  // distance of either method (3 dp filter chain, 4 dp averaged), so every one is a drop.
  sim::ParticleFrame frame;
  frame.spacing = kSpacing;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> jitter(-0.3f, 0.3f);
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j)
      for (int k = 0; k < 5; ++k)
        frame.positions.emplace_back((5 * i + jitter(rng)) * kSpacing,
                                     (5 * j + jitter(rng)) * kSpacing,
                                     (5 * k + jitter(rng)) * kSpacing);
  SurfaceParams chain;
  SurfaceParams averaged;
  averaged.method = SmoothMethod::AveragedPositions;
  SurfaceStats sc, sa;
  const render::Mesh mc = reconstructSurface(frame, chain, &sc);
  const render::Mesh ma = reconstructSurface(frame, averaged, &sa);
  EXPECT_EQ(sc.particlesIsolated, frame.size());
  EXPECT_EQ(sa.particlesIsolated, frame.size());
  EXPECT_EQ(sc.particlesRasterized, frame.size());
  EXPECT_TRUE(isClosedAndOriented(mc));
  EXPECT_TRUE(identical(mc, ma)) << "a drop is a drop, whatever the smoothing method";
  // Each drop stands for dp^3 of fluid: its sphere has the volume-equivalent radius 0.62 dp plus
  // a quarter voxel for the marching-cubes polyhedron, which lies inside a sphere this small
  // (measured 0.98 dp^3 per drop at the default voxel, 1.15 at voxel_ratio 0.25; docs/surface.md,
  // "Spray"). The filter chain used to leave a lone drop 0.28 dp in radius, 0.09 dp^3.
  const double perDrop = signedVolume(mc) / frame.size() / std::pow(kSpacing, 3);
  EXPECT_NEAR(perDrop, 1.0, 0.05);
  SurfaceParams fine;
  fine.voxelRatio = 0.25;
  const double perDropFine =
      signedVolume(reconstructSurface(frame, fine)) / frame.size() / std::pow(kSpacing, 3);
  EXPECT_NEAR(perDropFine, 1.0, 0.2);
}

TEST(Surface, ReconstructionIsDeterministicAcrossRunsAndThreadCounts) {
  const sim::ParticleFrame frame = splash(1500);
  SurfaceParams params;
  params.adaptivity = 0.3;  // the adaptive path merges polygons: check it too
  const render::Mesh a = reconstructSurface(frame, params);
  const render::Mesh b = reconstructSurface(frame, params);
  ASSERT_FALSE(a.empty());
  EXPECT_TRUE(identical(a, b));

  render::Mesh serial;
  tbb::task_arena one(1);
  one.execute([&] { serial = reconstructSurface(frame, params); });
  EXPECT_TRUE(identical(a, serial)) << "output depends on the thread count";

  params.adaptivity = 0.0;
  const render::Mesh c = reconstructSurface(frame, params);
  const render::Mesh d = reconstructSurface(frame, params);
  EXPECT_TRUE(identical(c, d));
}

TEST(Surface, DefaultsAreValid) {
  EXPECT_TRUE(SurfaceParams{}.validate().empty());
}

TEST(Surface, TooCoarseVoxelIsAnErrorWithItsJsonPath) {
  SurfaceParams params;
  params.voxelRatio = 0.8;  // radius 1.0 / 0.8 = 1.25 voxels < 1.5
  const auto errors = params.validate();
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0].rfind("/surface/voxel_ratio: ", 0), 0u) << errors[0];
  EXPECT_NE(errors[0].find("1.5"), std::string::npos) << errors[0];
  // Rejected, not silently turned into an empty mesh.
  EXPECT_THROW(reconstructSurface(latticeBlock(4), params), InputError);

  params.radiusRatio = 1.5;  // exactly 1.5 voxels is what OpenVDB still rasterises
  params.voxelRatio = 1.0;
  EXPECT_TRUE(params.validate().empty());
}

TEST(Surface, EveryBadValueIsReportedAtOnce) {
  SurfaceParams params;
  params.voxelRatio = -1.0;
  params.radiusRatio = 0.5;  // spheres leave holes in a lattice
  params.adaptivity = 1.5;
  params.smoothIterations = -1;
  const auto errors = params.validate();
  ASSERT_EQ(errors.size(), 4u);
  EXPECT_EQ(errors[0].rfind("/surface/voxel_ratio: ", 0), 0u) << errors[0];
  EXPECT_EQ(errors[1].rfind("/surface/radius_ratio: ", 0), 0u) << errors[1];
  EXPECT_EQ(errors[2].rfind("/surface/adaptivity: ", 0), 0u) << errors[2];
  EXPECT_EQ(errors[3].rfind("/surface/smooth_iterations: ", 0), 0u) << errors[3];

  SurfaceParams nan;
  nan.voxelRatio = std::nan("");
  ASSERT_EQ(nan.validate().size(), 1u);
  EXPECT_EQ(nan.validate()[0].rfind("/surface/voxel_ratio: ", 0), 0u);
}

TEST(Surface, EmptyFrameGivesEmptyMesh) {
  sim::ParticleFrame frame;
  frame.spacing = kSpacing;
  SurfaceStats stats;
  stats.triangles = 99;  // overwritten, not accumulated
  const render::Mesh mesh = reconstructSurface(frame, {}, &stats);
  EXPECT_TRUE(mesh.empty());
  EXPECT_TRUE(mesh.vertices.empty());
  EXPECT_EQ(stats.triangles, 0u);
  EXPECT_EQ(stats.particlesRasterized, 0u);
}

TEST(Surface, BadFramesThrowTypedErrors) {
  sim::ParticleFrame flat = latticeBlock(3);
  flat.dimension = 2;
  EXPECT_THROW(reconstructSurface(flat, {}), Error);

  sim::ParticleFrame broken = latticeBlock(3);
  broken.positions[5].y() = std::nanf("");
  EXPECT_THROW(reconstructSurface(broken, {}), NumericalError);

  sim::ParticleFrame noSpacing = latticeBlock(3);
  noSpacing.spacing = 0.0;
  EXPECT_THROW(reconstructSurface(noSpacing, {}), InputError);
}

std::filesystem::path scratchDir(const std::string& name) {
  // The process id keeps concurrent runs of the suite (several build folders) apart.
  const auto dir = std::filesystem::temp_directory_path() /
                   ("sluice_unit_surface_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::string readAll(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST(Surface, PlyIsBinaryWithExactLayoutAndNoTemporaryLeft) {
  const render::Mesh mesh = reconstructSurface(latticeBlock(4), {});
  ASSERT_FALSE(mesh.empty());
  const auto dir = scratchDir("ply");
  const auto path = dir / "mesh.ply";
  writePly(path, mesh);
  const std::string bytes = readAll(path);
  const std::string endHeader = "end_header\n";
  const auto headerEnd = bytes.find(endHeader);
  ASSERT_NE(headerEnd, std::string::npos);
  const std::string header = bytes.substr(0, headerEnd + endHeader.size());
  EXPECT_EQ(header.rfind("ply\nformat binary_little_endian 1.0\n", 0), 0u);
  EXPECT_NE(header.find("element vertex " + std::to_string(mesh.vertices.size()) + "\n"),
            std::string::npos);
  EXPECT_NE(header.find("element face " + std::to_string(mesh.triangles.size()) + "\n"),
            std::string::npos);
  // 6 floats per vertex, 1 count byte + 3 uint32 per triangle.
  EXPECT_EQ(bytes.size(), header.size() + mesh.vertices.size() * 24 + mesh.triangles.size() * 13);
  // The first vertex and the last triangle round-trip.
  float first[3];
  std::memcpy(first, bytes.data() + header.size(), sizeof first);
  EXPECT_EQ(first[0], mesh.vertices[0].x());
  EXPECT_EQ(first[2], mesh.vertices[0].z());
  std::uint32_t last[3];
  std::memcpy(last, bytes.data() + bytes.size() - 12, sizeof last);
  EXPECT_EQ(last[0], mesh.triangles.back()[0]);
  EXPECT_EQ(last[2], mesh.triangles.back()[2]);
  EXPECT_EQ(bytes[bytes.size() - 13], 3);
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir), {}), 1) << "temporary left";
  EXPECT_THROW(writePly(dir / "missing" / "mesh.ply", mesh), InputError);
  std::filesystem::remove_all(dir);
}

TEST(Surface, VdbExportWritesTheLevelSetAndLeavesTheMeshUnchanged) {
  const sim::ParticleFrame frame = latticeBlock(6);
  const auto dir = scratchDir("vdb");
  const render::Mesh plain = reconstructSurface(frame, {});
  const render::Mesh exported = reconstructSurface(frame, {}, nullptr, dir / "frame.vdb");
  EXPECT_TRUE(identical(plain, exported));
  const std::string bytes = readAll(dir / "frame.vdb");
  ASSERT_GT(bytes.size(), 8u);
  std::int64_t magic = 0;
  std::memcpy(&magic, bytes.data(), sizeof magic);
  EXPECT_EQ(magic, 0x56444220) << "not an OpenVDB file";  // OPENVDB_MAGIC, "VDB " read LE
  EXPECT_NE(bytes.find("surface"), std::string::npos) << "grid name missing";

  sim::ParticleFrame empty;
  empty.spacing = kSpacing;
  EXPECT_TRUE(reconstructSurface(empty, {}, nullptr, dir / "empty.vdb").empty());
  EXPECT_TRUE(std::filesystem::exists(dir / "empty.vdb"));
  EXPECT_THROW(reconstructSurface(frame, {}, nullptr, dir / "missing" / "f.vdb"), InputError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace sluice::surface
