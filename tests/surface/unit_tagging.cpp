// Surface tagging (kernel density deficit), tagged-only rasterisation against rasterising every
// particle, and the averaged-positions (Zhu & Bridson) method. Includes only the public headers.

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <unordered_map>

#include "common/errors.h"
#include "render/surface/surface.h"
#include "render/surface/tagging.h"

namespace sluice::surface {
namespace {

constexpr double kDp = 0.01;  // m

sim::ParticleFrame block(int nx, int ny, int nz, double jitter = 0.0, unsigned seed = 7) {
  sim::ParticleFrame f;
  f.spacing = kDp;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) {
        Eigen::Vector3f p((i + 0.5) * kDp, (j + 0.5) * kDp, (k + 0.5) * kDp);
        if (jitter > 0) p += float(jitter * kDp) * Eigen::Vector3f(u(rng), u(rng), u(rng));
        f.positions.push_back(p);
      }
  return f;
}

/// A hand-built dam-break frame: a jittered column collapsing into a wedge along the floor
/// (surge front), a thinning tongue ahead of it, and a few loose drops above it.
sim::ParticleFrame damBreakFrame() {
  sim::ParticleFrame f;
  f.spacing = kDp;
  std::mt19937 rng(2026);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 40; ++i) {
    // Column height falls linearly from 20 dp at the wall to 2 dp at the front.
    const int h = std::max(2, 20 - i / 2);
    for (int j = 0; j < h; ++j)
      for (int k = 0; k < 8; ++k) {
        Eigen::Vector3f p((i + 0.5) * kDp, (j + 0.5) * kDp, (k + 0.5) * kDp);
        p += 0.15f * float(kDp) * Eigen::Vector3f(u(rng), u(rng), u(rng));
        f.positions.push_back(p);
      }
  }
  for (int d = 0; d < 6; ++d)
    f.positions.emplace_back((30 + 1.7 * d) * kDp, (8 + 0.5 * d) * kDp, 4.0 * kDp);
  return f;
}

double volume(const render::Mesh& m) {
  double v = 0.0;
  for (const auto& t : m.triangles)
    v += m.vertices[t[0]].cast<double>().dot(
             m.vertices[t[1]].cast<double>().cross(m.vertices[t[2]].cast<double>())) /
         6.0;
  return v;
}

/// Largest distance from a vertex of `a` to the nearest vertex of `b` (hash grid of cell `cell`).
double maxNearestDistance(const render::Mesh& a, const render::Mesh& b, double cell) {
  std::unordered_map<long long, std::vector<Eigen::Vector3f>> grid;
  const auto key = [cell](long long x, long long y, long long z) {
    return (x * 73856093LL) ^ (y * 19349663LL) ^ (z * 83492791LL);
  };
  const auto coord = [cell](float v) { return static_cast<long long>(std::floor(v / cell)); };
  for (const auto& v : b.vertices)
    grid[key(coord(v.x()), coord(v.y()), coord(v.z()))].push_back(v);
  double worst = 0.0;
  for (const auto& v : a.vertices) {
    double best = 1e30;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          auto it = grid.find(key(coord(v.x()) + dx, coord(v.y()) + dy, coord(v.z()) + dz));
          if (it == grid.end()) continue;
          for (const auto& w : it->second)
            best = std::min(best, double((w - v).norm()));
        }
    worst = std::max(worst, best);
  }
  return worst;
}

TEST(Tagging, LatticeDensityIsOneInsideAndAboutHalfOnAFace) {
  const sim::ParticleFrame f = block(12, 12, 12);
  const std::vector<float> rho = relativeDensity(f, TaggingParams{});
  // Particle (i, j, k) at index (i * 12 + j) * 12 + k.
  const auto at = [&](int i, int j, int k) { return rho[(i * 12 + j) * 12 + k]; };
  EXPECT_NEAR(at(6, 6, 6), 1.0, 1e-5);
  EXPECT_NEAR(at(2, 6, 6), 1.0, 1e-5);  // the support is 2 dp: two layers see a full lattice
  // Default support 2.5 dp, poly6: a face keeps 0.75 of the interior density (the particle itself
  // and its face neighbours weigh most), the layer below 0.99, a corner 0.41.
  EXPECT_NEAR(at(6, 6, 0), 0.746, 0.005);
  EXPECT_NEAR(at(6, 6, 1), 0.99, 0.01);
  EXPECT_LT(at(0, 0, 0), at(0, 0, 6));  // an edge lacks more than a face, a corner more again
  EXPECT_NEAR(at(0, 0, 0), 0.408, 0.005);
}

TEST(Tagging, StillBlockInteriorUntaggedFacesTagged) {
  const int n = 12;
  sim::ParticleFrame f = block(n, n, n);
  EXPECT_TRUE(f.surfaceTags.empty());  // no tagging stage ran yet
  tagFrame(f, TaggingParams{});
  // The tag as the particle frame carries it (what the exports and the reconstruction read).
  const std::vector<std::uint8_t>& tags = f.surfaceTags;
  ASSERT_EQ(tags.size(), f.size());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const int depth = std::min({i, j, k, n - 1 - i, n - 1 - j, n - 1 - k});
        const std::uint8_t t = tags[(i * n + j) * n + k];
        if (depth == 0) {
          EXPECT_EQ(t, 1) << i << " " << j << " " << k;
        } else if (depth >= 2) {
          EXPECT_EQ(t, 0) << i << " " << j << " " << k;
        }
      }
}

/// Fractions of face particles and of particles 3 or more layers deep that are tagged, for a
/// block of n^3 with every position moved uniformly by up to +-jitter dp per axis.
std::pair<double, double> taggedFractions(int n, double jitter) {
  const sim::ParticleFrame f = block(n, n, n, jitter);
  const std::vector<std::uint8_t> tags = tagSurface(f, TaggingParams{});
  double deepTagged = 0, deep = 0, face = 0, faceTagged = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const int depth = std::min({i, j, k, n - 1 - i, n - 1 - j, n - 1 - k});
        const std::uint8_t t = tags[(i * n + j) * n + k];
        if (depth == 0) {
          ++face;
          faceTagged += t;
        } else if (depth >= 3) {
          ++deep;
          deepTagged += t;
        }
      }
  return {faceTagged / face, deepTagged / deep};
}

TEST(Tagging, JitteredBlockAndTwoDimensions) {
  // +-0.05 dp (measured relative density: faces 0.39..0.78, deep 0.98..1.02): exact.
  const auto [face5, deep5] = taggedFractions(14, 0.05);
  EXPECT_EQ(face5, 1.0);
  EXPECT_EQ(deep5, 0.0);
  // +-0.15 dp is noisier than a settled SPH fluid (deep 0.94..1.08, faces 0.34..0.85): the
  // margin is gone, so the check is statistical: most faces and few deep particles. The missed
  // faces cost nothing in the reconstruction (their interior fill reaches nearly as far as their
  // sphere; TaggedRaster tests on jittered blocks).
  const auto [face15, deep15] = taggedFractions(14, 0.15);
  EXPECT_GT(face15, 0.8);
  EXPECT_LT(deep15, 0.02);

  sim::ParticleFrame f2;
  f2.dimension = 2;
  f2.spacing = kDp;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j)
      f2.positions.emplace_back((i + 0.5) * kDp, (j + 0.5) * kDp, 0.0f);
  const std::vector<std::uint8_t> t2 = tagSurface(f2, TaggingParams{});
  EXPECT_EQ(t2[0 * 10 + 5], 1);
  EXPECT_EQ(t2[5 * 10 + 5], 0);
  EXPECT_EQ(t2[9 * 10 + 9], 1);
}

TEST(Tagging, DensityMatchesABruteForceSumAndTheTagPassMatchesTheDensities) {
  // The density pass visits only the cells a particle's support can reach (rows cut to their
  // chord) and the tag pass stops once a sum reaches the interior bound: checked against an
  // O(n^2) sum over every pair, and the tags against the densities, on a disordered frame with
  // loose drops and in 2D, at a threshold that puts many particles near the bound.
  sim::ParticleFrame f = damBreakFrame();
  f.positions.emplace_back(0.11f, 0.31f, 0.05f);  // far from everything: the self term alone
  sim::ParticleFrame f2;
  f2.dimension = 2;
  f2.spacing = kDp;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-0.3f, 0.3f);
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 12 - i / 3; ++j)
      f2.positions.emplace_back((i + 0.5f + u(rng)) * kDp, (j + 0.5f + u(rng)) * kDp, 0.0f);
  for (const sim::ParticleFrame* frame : {&f, &f2}) {
    for (const double threshold : {0.15, 0.05, 0.3}) {
      TaggingParams p;
      p.threshold = threshold;
      const std::vector<float> rho = relativeDensity(*frame, p);
      if (threshold == 0.15) {
        const double support = p.supportRatio * kDp;
        const double norm = latticeDensity(frame->dimension, p.supportRatio);
        for (std::size_t i = 0; i < frame->size(); ++i) {
          double sum = 0.0;
          for (const auto& q : frame->positions) {
            const double q2 =
                (q - frame->positions[i]).cast<double>().squaredNorm() / (support * support);
            if (q2 < 1.0) sum += std::pow(1.0 - q2, 3);
          }
          ASSERT_NEAR(rho[i], sum / norm, 1e-5) << "particle " << i;
        }
      }
      EXPECT_EQ(tagSurface(*frame, p), tagSurface(rho, threshold)) << threshold;
    }
  }
}

TEST(Tagging, ExpandTagsReachesTheGivenRadius) {
  const sim::ParticleFrame f = block(10, 1, 1);  // a row of particles 1 dp apart
  std::vector<std::uint8_t> tags(10, 0);
  tags[0] = 1;
  const auto out = expandTags(f, tags, 2.5 * kDp);
  EXPECT_EQ(out, (std::vector<std::uint8_t>{1, 1, 1, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_THROW(expandTags(f, std::vector<std::uint8_t>(3), kDp), Error);
  // Each tagged particle marks the untagged ones within reach, searching only the cells its
  // sphere reaches (a scatter, not a search per particle): checked against every pair on a
  // disordered 3D frame with loose drops and a 2D one, with the surface tags and with a sparse
  // random tagging (tags deep inside, far from the rest), at radii that put the reach at and
  // between cell boundaries.
  sim::ParticleFrame f2;
  f2.dimension = 2;
  f2.spacing = kDp;
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-0.3f, 0.3f);
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 12 - i / 3; ++j)
      f2.positions.emplace_back((i + 0.5f + u(rng)) * kDp, (j + 0.5f + u(rng)) * kDp, 0.0f);
  for (const sim::ParticleFrame& frame : {damBreakFrame(), f2}) {
    std::vector<std::uint8_t> sparse(frame.size(), 0);
    for (std::size_t i = 0; i < frame.size(); i += 97)
      sparse[i] = 1;
    for (const auto& t : {tagSurface(frame, TaggingParams{}), sparse}) {
      for (const double radius : {1.5 * kDp, 2.0 * kDp, 3.3 * kDp}) {
        std::vector<std::uint8_t> expected = t;
        const float r2 = static_cast<float>(radius * radius);
        for (std::size_t i = 0; i < frame.size(); ++i)
          for (std::size_t j = 0; j < frame.size() && !expected[i]; ++j)
            if (t[j] && (frame.positions[j] - frame.positions[i]).squaredNorm() < r2)
              expected[i] = 1;
        ASSERT_EQ(expandTags(frame, t, radius), expected) << radius;
        EXPECT_GT(std::count(expected.begin(), expected.end(), 1),
                  std::count(t.begin(), t.end(), 1));
      }
    }
  }
}

TEST(Tagging, InvalidParamsAreRejected) {
  TaggingParams p;
  p.threshold = 1.5;
  EXPECT_EQ(p.validate().size(), 1u);
  EXPECT_THROW(tagSurface(block(2, 2, 2), p), InputError);
}

/// `tolerance` in voxels.
void expectTaggedMatchesAll(const sim::ParticleFrame& frame, SmoothMethod method,
                            double tolerance = 1.0) {
  SurfaceParams tagged;
  tagged.method = method;
  SurfaceParams all = tagged;
  all.taggedRaster = false;
  SurfaceStats st, sa;
  const render::Mesh mt = reconstructSurface(frame, tagged, &st);
  const render::Mesh ma = reconstructSurface(frame, all, &sa);
  ASSERT_FALSE(ma.empty());
  EXPECT_LT(st.particlesTagged, frame.size());
  const double voxel = tagged.voxelRatio * kDp;
  // Within one voxel both ways; no inner shell (which would double the triangles).
  EXPECT_LT(maxNearestDistance(mt, ma, voxel), tolerance * voxel);
  EXPECT_LT(maxNearestDistance(ma, mt, voxel), tolerance * voxel);
  EXPECT_NEAR(double(mt.triangles.size()) / ma.triangles.size(), 1.0, 0.05);
  EXPECT_NEAR(volume(mt) / volume(ma), 1.0, 0.01);
}

TEST(TaggedRaster, MatchesAllParticlesOnABlock) {
  expectTaggedMatchesAll(block(16, 16, 16), SmoothMethod::FilterChain);
}

TEST(TaggedRaster, MatchesAllParticlesOnAJitteredBlock) {
  expectTaggedMatchesAll(block(16, 12, 16, 0.15), SmoothMethod::FilterChain);
}

TEST(TaggedRaster, MatchesAllParticlesOnADamBreakFrame) {
  expectTaggedMatchesAll(damBreakFrame(), SmoothMethod::FilterChain);
}

TEST(TaggedRaster, MatchesAllParticlesWithAveragedPositions) {
  // The shell is the tagged particles and those within one averaging support of them
  // (expandTags): without them the surface lay 1.17 voxels off.
  expectTaggedMatchesAll(damBreakFrame(), SmoothMethod::AveragedPositions);
}

TEST(TaggedRaster, ReadsTheFrameTagsAndRunsAreIdentical) {
  const sim::ParticleFrame untagged = damBreakFrame();
  sim::ParticleFrame f = untagged;
  tagFrame(f, TaggingParams{});
  ASSERT_EQ(f.surfaceTags.size(), f.size());
  EXPECT_EQ(f.surfaceTags, tagSurface(f, TaggingParams{}));
  SurfaceStats a, b, u;
  const render::Mesh ma = reconstructSurface(f, SurfaceParams{}, &a);
  const render::Mesh mb = reconstructSurface(f, SurfaceParams{}, &b);
  // An untagged frame is tagged inside the reconstruction with the same params: same mesh.
  const render::Mesh mu = reconstructSurface(untagged, SurfaceParams{}, &u);
  EXPECT_EQ(a.particlesTagged,
            std::size_t(std::count(f.surfaceTags.begin(), f.surfaceTags.end(), 1)));
  EXPECT_EQ(u.particlesTagged, a.particlesTagged);
  for (const render::Mesh* m : {&mb, &mu}) {
    ASSERT_EQ(ma.vertices.size(), m->vertices.size());
    ASSERT_EQ(ma.triangles.size(), m->triangles.size());
    EXPECT_EQ(0, std::memcmp(ma.vertices.data(), m->vertices.data(),
                             ma.vertices.size() * sizeof(Eigen::Vector3f)));
    EXPECT_EQ(0, std::memcmp(ma.triangles.data(), m->triangles.data(),
                             ma.triangles.size() * sizeof(ma.triangles[0])));
  }

  // The reconstruction uses the frame's tags as they are: every particle tagged is the
  // all-particle raster (no interior fill), the same mesh as tagged_raster: false.
  sim::ParticleFrame allTagged = untagged;
  allTagged.surfaceTags.assign(allTagged.size(), 1);
  SurfaceParams allParams;
  allParams.taggedRaster = false;
  SurfaceStats t;
  const render::Mesh mt = reconstructSurface(allTagged, SurfaceParams{}, &t);
  const render::Mesh mall = reconstructSurface(untagged, allParams);
  EXPECT_EQ(t.particlesTagged, allTagged.size());
  ASSERT_EQ(mt.vertices.size(), mall.vertices.size());
  EXPECT_EQ(0, std::memcmp(mt.vertices.data(), mall.vertices.data(),
                           mt.vertices.size() * sizeof(Eigen::Vector3f)));
  // No particle tagged: no shell, only the interior fill's voxel mask, a different surface.
  sim::ParticleFrame noneTagged = untagged;
  noneTagged.surfaceTags.assign(noneTagged.size(), 0);
  SurfaceStats z;
  const render::Mesh mz = reconstructSurface(noneTagged, SurfaceParams{}, &z);
  EXPECT_EQ(z.particlesTagged, 0u);
  EXPECT_EQ(z.particlesIsolated, 0u);  // only tagged particles can be spray
  ASSERT_FALSE(mz.empty());
  EXPECT_TRUE(mz.vertices.size() != ma.vertices.size() ||
              std::memcmp(mz.vertices.data(), ma.vertices.data(),
                          ma.vertices.size() * sizeof(Eigen::Vector3f)) != 0);

  // Tags that are not one per particle are a caller's error, not a guess.
  sim::ParticleFrame stale = untagged;
  stale.surfaceTags.assign(stale.size() - 1, 0);
  EXPECT_THROW(reconstructSurface(stale, SurfaceParams{}), Error);
}

TEST(AveragedPositions, LoneDropSurvivesAndTwoDropsStaySeparate) {
  SurfaceParams p;
  p.method = SmoothMethod::AveragedPositions;
  const double halfVoxel = 0.5 * p.voxelRatio * kDp;
  const Eigen::Vector3f c(0.0123f, 0.0456f, -0.0078f);
  const float mid = c.x() + 1.5f * kDp;  // between the drops of the second frame
  const auto meanRadius = [mid](const render::Mesh& m, const Eigen::Vector3f& centre, bool left) {
    double sum = 0.0;
    int n = 0;
    for (const auto& v : m.vertices) {
      if ((v.x() < mid) != left) continue;
      sum += (v - centre).norm();
      ++n;
    }
    return n ? sum / n : 0.0;
  };
  // A lone particle has no neighbour within two averaging supports: spray, its own sphere of the
  // volume-equivalent radius (3/4pi)^(1/3) dp = 0.62 dp (docs/surface.md, "Spray"), within half
  // a voxel.
  sim::ParticleFrame one;
  one.spacing = kDp;
  one.positions.push_back(c);
  SurfaceStats s1;
  const render::Mesh m1 = reconstructSurface(one, p, &s1);
  ASSERT_FALSE(m1.empty());
  EXPECT_EQ(s1.particlesIsolated, 1u);
  EXPECT_NEAR(meanRadius(m1, c, true), std::cbrt(3.0 / (4.0 * 3.14159265358979)) * kDp, halfVoxel);

  // Two particles 3 dp apart average together where their supports overlap: no spray, each a
  // Zhu & Bridson sphere of radius r eroded by the volume calibration r - dp/2, i.e. dp/2, and
  // no bridge between them.
  sim::ParticleFrame two = one;
  two.positions.push_back(c + Eigen::Vector3f(3.0f * kDp, 0, 0));
  SurfaceStats s2;
  const render::Mesh m2 = reconstructSurface(two, p, &s2);
  EXPECT_EQ(s2.particlesIsolated, 0u);
  for (const auto& v : m2.vertices)
    EXPECT_GT(std::abs(v.x() - mid), 0.25f * kDp);
  EXPECT_NEAR(meanRadius(m2, c, true), 0.5 * kDp, halfVoxel);
  EXPECT_NEAR(meanRadius(m2, two.positions[1], false), 0.5 * kDp, halfVoxel);
}

TEST(Spray, IsolatedParticlesAreThoseWithoutANeighbourInTheRadius) {
  sim::ParticleFrame f;
  f.spacing = kDp;
  f.positions = {{0, 0, 0}, {2.0f * kDp, 0, 0}, {10.0f * kDp, 0, 0}, {20.0f * kDp, 0, 0}};
  const std::vector<std::uint8_t> all(4, 1);
  EXPECT_EQ(isolatedParticles(f, 3.0 * kDp, all), (std::vector<std::uint8_t>{0, 0, 1, 1}));
  EXPECT_EQ(isolatedParticles(f, 1.5 * kDp, all), (std::vector<std::uint8_t>{1, 1, 1, 1}));
  EXPECT_EQ(isolatedParticles(f, 12.0 * kDp, all), (std::vector<std::uint8_t>{0, 0, 0, 0}));
  // Only candidates are examined; the others are never isolated.
  EXPECT_EQ(isolatedParticles(f, 3.0 * kDp, {1, 1, 0, 1}), (std::vector<std::uint8_t>{0, 0, 0, 1}));
  EXPECT_THROW(isolatedParticles(f, kDp, std::vector<std::uint8_t>(3, 1)), Error);
}

}  // namespace
}  // namespace sluice::surface
