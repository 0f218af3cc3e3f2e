// 2D water region (marching squares): area, winding, drops, determinism.

#include <gtest/gtest.h>

#include <cstring>

#include "common/errors.h"
#include "render/surface/contour2d.h"

namespace sluice::surface {
namespace {

constexpr double kDp = 0.01;  // m

sim::ParticleFrame frame2d() {
  sim::ParticleFrame f;
  f.dimension = 2;
  f.spacing = kDp;
  return f;
}

sim::ParticleFrame block2d(int nx, int ny) {
  sim::ParticleFrame f = frame2d();
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      f.positions.emplace_back((i + 0.5) * kDp, (j + 0.5) * kDp, 0.0f);
  return f;
}

double signedArea(const render::Mesh& m) {
  double a = 0.0;
  for (const auto& t : m.triangles) {
    const auto& p = m.vertices[t[0]];
    const auto& q = m.vertices[t[1]];
    const auto& r = m.vertices[t[2]];
    a += 0.5 * ((q.x() - p.x()) * (r.y() - p.y()) - (r.x() - p.x()) * (q.y() - p.y()));
  }
  return a;
}

TEST(Contour2d, BlockAreaIsTheFluidAreaAndTrianglesFaceUp) {
  const sim::ParticleFrame f = block2d(30, 20);
  ContourStats st;
  const render::Mesh m = contourRegion2d(f, ContourParams{}, &st);
  ASSERT_FALSE(m.empty());
  // Each particle owns dp^2; the rounded corners lose a little (tolerance 3%).
  const double fluid = 30 * 20 * kDp * kDp;
  EXPECT_NEAR(signedArea(m) / fluid, 1.0, 0.03);
  EXPECT_NEAR(st.area, signedArea(m), 1e-9);
  for (const auto& t : m.triangles) {
    const auto& p = m.vertices[t[0]];
    const auto& q = m.vertices[t[1]];
    const auto& r = m.vertices[t[2]];
    EXPECT_GE((q.x() - p.x()) * (r.y() - p.y()) - (r.x() - p.x()) * (q.y() - p.y()), -1e-12);
  }
  for (const auto& v : m.vertices) {
    EXPECT_EQ(v.z(), 0.0f);
    // The faces sit about half a spacing beyond the outer particles: within a cell of dp/4 + dp/4.
    EXPECT_GT(v.x(), -0.5 * kDp);
    EXPECT_LT(v.x(), 30.5 * kDp);
  }
  ASSERT_EQ(m.normals.size(), m.vertices.size());
  EXPECT_EQ(m.normals[0].z(), 1.0f);
}

TEST(Contour2d, LoneDropsSurviveAndStaySeparate) {
  sim::ParticleFrame f = frame2d();
  f.positions.emplace_back(0.0f, 0.0f, 0.0f);
  const render::Mesh one = contourRegion2d(f, ContourParams{});
  ASSERT_FALSE(one.empty());
  const double a1 = signedArea(one);
  EXPECT_GT(a1, 0.5 * 3.14159 * 0.25 * kDp * kDp);  // at least half the disc of radius dp/2
  f.positions.emplace_back(float(3 * kDp), 0.0f, 0.0f);
  const render::Mesh two = contourRegion2d(f, ContourParams{});
  EXPECT_NEAR(signedArea(two), 2 * a1, 0.02 * a1);
  for (const auto& v : two.vertices)
    EXPECT_GT(std::abs(v.x() - 1.5 * kDp), 0.5 * kDp);
}

TEST(Contour2d, DeterministicAndValidated) {
  const sim::ParticleFrame f = block2d(7, 9);
  const render::Mesh a = contourRegion2d(f, ContourParams{});
  const render::Mesh b = contourRegion2d(f, ContourParams{});
  ASSERT_EQ(a.vertices.size(), b.vertices.size());
  EXPECT_EQ(0, std::memcmp(a.vertices.data(), b.vertices.data(),
                           a.vertices.size() * sizeof(a.vertices[0])));
  ContourParams bad;
  bad.cellRatio = 0.0;
  EXPECT_THROW(contourRegion2d(f, bad), InputError);
  sim::ParticleFrame f3 = f;
  f3.dimension = 3;
  EXPECT_THROW(contourRegion2d(f3, ContourParams{}), Error);
}

}  // namespace
}  // namespace sluice::surface
