// Sluice's own mesher (render/surface/mesher.h) against openvdb::tools::volumeToMesh, the mesher
// it replaces at adaptivity 0, and on random fields, where every ambiguous case occurs.

#include <gtest/gtest.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/VolumeToMesh.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <random>
#include <tuple>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "render/surface/mesher.h"

namespace {

using sluice::surface::detail::MesherStats;
using sluice::surface::detail::meshZeroCrossing;

/// Every directed edge of the mesh occurs once and its reverse once: closed, edge-manifold and
/// consistently wound. Returns the number of edges that break it.
std::size_t badEdges(const sluice::render::Mesh& m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k)
      ++directed[{t[k], t[(k + 1) % 3]}];
  std::size_t bad = 0;
  for (const auto& [e, n] : directed) {
    const auto back = directed.find({e.second, e.first});
    if (n != 1 || back == directed.end() || back->second != 1) ++bad;
  }
  return bad;
}

double signedVolume(const sluice::render::Mesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles) {
    const Eigen::Vector3d a = m.vertices[t[0]].cast<double>(), b = m.vertices[t[1]].cast<double>(),
                          c = m.vertices[t[2]].cast<double>();
    v += a.dot(b.cross(c)) / 6.0;
  }
  return v;
}

/// A grid of `n`^3 voxels of random values in [-1, 1] (a voxel of `inside` share negative),
/// voxel 0.1, framed by a layer of +1 so that the surface closes.
openvdb::FloatGrid::Ptr randomField(int n, double insideShare, unsigned seed) {
  openvdb::initialize();
  auto grid = openvdb::FloatGrid::create(1.0f);
  grid->setTransform(openvdb::math::Transform::createLinearTransform(0.1));
  auto acc = grid->getAccessor();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int x = -3; x < n - 3; ++x)
    for (int y = -3; y < n - 3; ++y)
      for (int z = -3; z < n - 3; ++z) {
        const bool frame = x == -3 || y == -3 || z == -3 || x == n - 4 || y == n - 4 || z == n - 4;
        const float r = u(rng);
        const float v =
            frame ? 1.0f
                  : (r < insideShare ? -r / float(insideShare)
                                     : (r - float(insideShare)) / float(1.0 - insideShare));
        acc.setValueOn(openvdb::Coord(x, y, z), v);
      }
  return grid;
}

using Point = std::array<float, 3>;
std::vector<Point> sortedPoints(const std::vector<Point>& p) {
  std::vector<Point> s = p;
  std::sort(s.begin(), s.end());
  return s;
}

TEST(Mesher, RandomFieldsGiveClosedManifoldMeshesWoundOutward) {
  // Noise is the hard case: nearly every cell is crossed and many faces are ambiguous, including
  // the pairs of cells that would join both segments of their shared face into one patch each.
  std::size_t split = 0, ambiguous = 0;
  for (const double share : {0.2, 0.5, 0.8}) {
    for (unsigned seed = 1; seed <= 3; ++seed) {
      const auto grid = randomField(24, share, seed);
      sluice::render::Mesh mesh;
      MesherStats stats;
      meshZeroCrossing(*grid, mesh, &stats);
      ASSERT_GT(mesh.triangles.size(), 1000u);
      EXPECT_EQ(badEdges(mesh), 0u) << "inside share " << share << ", seed " << seed;
      EXPECT_GT(signedVolume(mesh), 0.0);
      EXPECT_EQ(mesh.normals.size(), mesh.vertices.size());
      split += stats.splitFaces;
      ambiguous += stats.ambiguousCells;
      // Every vertex is used.
      std::vector<char> used(mesh.vertices.size(), 0);
      for (const auto& t : mesh.triangles)
        for (auto v : t)
          used[v] = 1;
      EXPECT_EQ(std::count(used.begin(), used.end(), 0), 0);
    }
  }
  EXPECT_GT(ambiguous, 1000u);
  EXPECT_GT(split, 10u) << "the fields never reached the faces that need an extra vertex";
}

TEST(Mesher, SphereMatchesVolumeToMeshVertexForVertex) {
  openvdb::initialize();
  // Off-centre so that the sphere meets the leaves and tiles at no particular place.
  const auto grid = openvdb::tools::createLevelSetSphere<openvdb::FloatGrid>(
      1.0f, openvdb::Vec3f(0.13f, -0.21f, 0.05f), 0.043f, 3.0f);
  sluice::render::Mesh mesh;
  meshZeroCrossing(*grid, mesh);
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> tris;
  std::vector<openvdb::Vec4I> quads;
  openvdb::tools::volumeToMesh(*grid, points, tris, quads, 0.0, 0.0);
  ASSERT_GT(points.size(), 1000u);
  ASSERT_EQ(mesh.vertices.size(), points.size());
  EXPECT_EQ(mesh.triangles.size(), tris.size() + 2 * quads.size());
  EXPECT_EQ(badEdges(mesh), 0u);

  std::vector<Point> mine, theirs;
  for (const auto& v : mesh.vertices)
    mine.push_back({v.x(), v.y(), v.z()});
  for (const auto& p : points)
    theirs.push_back({p.x(), p.y(), p.z()});
  mine = sortedPoints(mine);
  theirs = sortedPoints(theirs);
  double worst = 0.0;
  for (std::size_t i = 0; i < mine.size(); ++i)
    for (int a = 0; a < 3; ++a)
      worst = std::max(worst, double(std::abs(mine[i][a] - theirs[i][a])));
  EXPECT_LT(worst, 1e-6) << "m; the voxel is 0.043 m";

  // The enclosed volume is volumeToMesh's and the sphere's (4/3 pi r^3, to the polyhedron's
  // faceting: 0.3 % at 23 voxels).
  const double sphere = 4.0 / 3.0 * M_PI;
  EXPECT_NEAR(signedVolume(mesh) / sphere, 1.0, 0.005);

  // The normals point out of the sphere.
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3f out =
        (mesh.vertices[i] - Eigen::Vector3f(0.13f, -0.21f, 0.05f)).normalized();
    ASSERT_GT(mesh.normals[i].dot(out), 0.99f);
  }
}

/// The number of connected pieces of the mesh (triangles sharing a vertex are connected).
int pieces(const sluice::render::Mesh& m) {
  std::vector<std::uint32_t> parent(m.vertices.size());
  for (std::uint32_t i = 0; i < parent.size(); ++i)
    parent[i] = i;
  const auto find = [&](std::uint32_t v) {
    while (parent[v] != v)
      v = parent[v] = parent[parent[v]];
    return v;
  };
  for (const auto& t : m.triangles) {
    parent[find(t[1])] = find(t[0]);
    parent[find(t[2])] = find(t[0]);
  }
  int n = 0;
  for (std::uint32_t i = 0; i < parent.size(); ++i)
    n += find(i) == i;
  return n;
}

TEST(Mesher, AmbiguousFaceJoinsItsInsideCornersWhereTheBilinearSaddleIsInside) {
  // Two inside voxels diagonal on one cell face, everything else outside. The bilinear surface
  // on the face joins them when the inside values outweigh the outside ones (|inside| >
  // |outside|: the saddle is inside), else it keeps them apart: one piece, or two.
  openvdb::initialize();
  for (const auto& [inside, outside, expected] :
       {std::tuple{-1.0f, 0.1f, 1}, std::tuple{-0.1f, 1.0f, 2}}) {
    auto grid = openvdb::FloatGrid::create(outside);
    grid->setTransform(openvdb::math::Transform::createLinearTransform(0.1));
    auto acc = grid->getAccessor();
    for (int x = -2; x <= 3; ++x)
      for (int y = -2; y <= 3; ++y)
        for (int z = -2; z <= 3; ++z)
          acc.setValueOn(openvdb::Coord(x, y, z), outside);
    acc.setValueOn(openvdb::Coord(0, 0, 0), inside);
    acc.setValueOn(openvdb::Coord(1, 1, 0), inside);
    sluice::render::Mesh mesh;
    MesherStats stats;
    meshZeroCrossing(*grid, mesh, &stats);
    EXPECT_EQ(pieces(mesh), expected) << "inside " << inside << ", outside " << outside;
    EXPECT_EQ(badEdges(mesh), 0u);
    EXPECT_GT(signedVolume(mesh), 0.0);
    EXPECT_EQ(stats.ambiguousCells, 2u);  // the two cells sharing the face
  }
}

TEST(Mesher, SameMeshOnEveryRun) {
  const auto grid = randomField(20, 0.5, 7);
  sluice::render::Mesh a, b;
  meshZeroCrossing(*grid, a);
  meshZeroCrossing(*grid, b);
  EXPECT_EQ(a.vertices, b.vertices);
  EXPECT_EQ(a.normals, b.normals);
  EXPECT_EQ(a.triangles, b.triangles);
}

TEST(Mesher, EmptyAndUncrossedGridsGiveNoTriangles) {
  openvdb::initialize();
  auto grid = openvdb::FloatGrid::create(1.0f);
  sluice::render::Mesh mesh;
  meshZeroCrossing(*grid, mesh);
  EXPECT_TRUE(mesh.empty());
  grid->tree().setValueOn(openvdb::Coord(3, 4, 5), 0.5f);  // a leaf, no crossing
  meshZeroCrossing(*grid, mesh);
  EXPECT_TRUE(mesh.empty());
  EXPECT_TRUE(mesh.vertices.empty());
}

}  // namespace
