// Known-answer renders of meshes: a sphere in front of the camera, flipped winding, missing
// normals, an empty mesh with the floor, and byte-for-byte repeatability.

#include <gtest/gtest.h>

#include <string>
#include <thread>

#include "common/errors.h"
#include "render/common/mesh_normals.h"
#include "render/gl/renderer.h"
#include "render_test_util.h"

namespace sluice::render {
namespace {

using test::chromaticity;
using test::expectedSky;
using test::linearOf;
using test::maxChannelDifference;

/// Camera on +z looking at a sphere of radius 0.6 at the origin; the tank is a shallow box
/// under the sphere, narrow enough that every image corner sees only sky.
View sphereView() {
  View view;
  view.width = 320;
  view.height = 180;
  view.camera.position = {0.0f, 0.0f, 3.0f};
  view.camera.target = {0.0f, 0.0f, 0.0f};
  view.camera.up = {0.0f, 1.0f, 0.0f};
  view.camera.fovYDegrees = 45.0f;
  view.containerMin = {-0.8f, -1.0f, -0.8f};
  view.containerMax = {0.8f, -0.7f, 0.8f};
  return view;
}

Mesh sphere() {
  return test::uvSphere({0.0f, 0.0f, 0.0f}, 0.6f, 96, 48);
}

TEST(RenderMesh, SphereMeshIsWoundCounterClockwiseOutward) {
  // Guards the test geometry itself: every triangle's cross product points away from the centre.
  const Mesh mesh = sphere();
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f a = mesh.vertices[t[0]], b = mesh.vertices[t[1]], c = mesh.vertices[t[2]];
    ASSERT_GT((b - a).cross(c - a).dot(a + b + c), 0.0f);
  }
}

TEST(RenderMesh, SphereCentreIsWaterAndCornersAreSky) {
  // Opaque water (absorption off): the body colour is waterColor lit; the transmitted light of
  // the default look is tested in render_effects.
  View view = sphereView();
  view.look.absorption = false;
  Renderer renderer(view.width, view.height);
  const Image image = renderer.renderMesh(sphere(), view);
  ASSERT_EQ(image.width, view.width);
  ASSERT_EQ(image.height, view.height);

  // Corners: the analytic gradient at rows 0 and h-1, within one 8-bit level (rounding).
  const int w = view.width, h = view.height;
  for (const auto& [x, y] : {std::pair{0, 0}, {w - 1, 0}, {0, h - 1}, {w - 1, h - 1}}) {
    EXPECT_LE(maxChannelDifference(image.pixel(x, y), expectedSky(view, y)), 1)
        << "corner " << x << "," << y;
  }

  // Centre: the sphere faces the camera head-on, where Fresnel reflectance is 2 % and the
  // highlight is far away, so the colour is the water albedo under light: its linear
  // chromaticity must match waterColor's within 0.04, and it must be far from the sky there.
  const std::uint8_t* centre = image.pixel(w / 2, h / 2);
  const Eigen::Vector3f got = chromaticity(linearOf(centre));
  const Eigen::Vector3f want = chromaticity(view.waterColor);
  EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 0.04f)
      << "centre rgb " << int(centre[0]) << " " << int(centre[1]) << " " << int(centre[2]);
  EXPECT_GT(maxChannelDifference(centre, expectedSky(view, h / 2)), 40);
}

TEST(RenderMesh, SideFacingTheLightIsBrighter) {
  // The light travels along (-0.4, -1, -0.3): it comes from the upper right, so a point on the
  // sphere up and right of the centre is lit more than the mirrored point down and left.
  View view = sphereView();
  view.drawContainer = false;
  view.look.absorption = false;  // diffuse lighting alone, no sky seen through the water
  Renderer renderer(view.width, view.height);
  const Image image = renderer.renderMesh(sphere(), view);
  const Eigen::Vector2f lit = test::project(view, {0.3f, 0.3f, 0.42f});
  const Eigen::Vector2f dark = test::project(view, {-0.3f, -0.3f, 0.42f});
  const float litLuma = linearOf(image.pixel(int(lit.x()), int(lit.y()))).sum();
  const float darkLuma = linearOf(image.pixel(int(dark.x()), int(dark.y()))).sum();
  EXPECT_GT(litLuma, 1.5f * darkLuma);
}

TEST(RenderMesh, FlippedWindingAndNormalsStillRenderTheSameSurface) {
  // Decision: the water is drawn two-sided and the shading normal is turned towards the eye, so
  // a mesh whose winding (and hence computed normals) or given normals are flipped still shows
  // as the same surface. Rasterisation of the reversed triangles may differ at a few edge
  // samples, so compare with a mean tolerance of half a level and 3 levels at the centre.
  const View view = sphereView();
  Renderer renderer(view.width, view.height);
  const Mesh good = sphere();
  const Image reference = renderer.renderMesh(good, view);

  Mesh flipped = good;
  for (auto& t : flipped.triangles)
    std::swap(t[1], t[2]);
  for (auto& n : flipped.normals)
    n = -n;
  const Image a = renderer.renderMesh(flipped, view);
  EXPECT_LT(test::meanAbsDifference(a, reference), 0.5);

  flipped.normals.clear();  // computed from the (reversed) winding: they point inwards
  const Image b = renderer.renderMesh(flipped, view);
  EXPECT_LT(test::meanAbsDifference(b, reference), 0.5);
  const int w = view.width, h = view.height;
  EXPECT_LE(maxChannelDifference(b.pixel(w / 2, h / 2), {reference.pixel(w / 2, h / 2)[0],
                                                         reference.pixel(w / 2, h / 2)[1],
                                                         reference.pixel(w / 2, h / 2)[2]}),
            3);
}

TEST(RenderMesh, MissingNormalsAreComputedAreaWeighted) {
  Mesh mesh = sphere();
  const std::vector<Eigen::Vector3f> computed = areaWeightedNormals(mesh);
  ASSERT_EQ(computed.size(), mesh.normals.size());
  // Vertices with a full ring of triangles (not on the UV seam, which is split, nor at the split
  // poles): the area-weighted normal is within 1 degree of the analytic one (the ring next to a
  // pole is the worst, about 0.6 degree, because the pole row has one triangle per quad).
  const int slices = 96, stacks = 48;
  for (int j = 1; j < stacks; ++j) {
    for (int i = 1; i < slices; ++i) {
      const std::size_t v = static_cast<std::size_t>(j * (slices + 1) + i);
      EXPECT_GT(computed[v].dot(mesh.normals[v]), std::cos(1.0f * M_PI / 180.0f)) << i << "," << j;
      EXPECT_NEAR(computed[v].norm(), 1.0f, 1e-5f);
    }
  }
  // A vertex no triangle uses (the first north-pole copy) gets the documented +y fallback.
  EXPECT_TRUE(computed[0].isApprox(Eigen::Vector3f::UnitY()));
  const View view = sphereView();
  Renderer renderer(view.width, view.height);
  const Image withNormals = renderer.renderMesh(mesh, view);
  mesh.normals.clear();
  const Image without = renderer.renderMesh(mesh, view);
  EXPECT_LT(test::meanAbsDifference(withNormals, without), 0.25);
}

TEST(RenderMesh, EmptyMeshRendersSkyAndFloor) {
  View view = sphereView();
  Renderer renderer(view.width, view.height);

  view.drawContainer = false;
  const Image skyOnly = renderer.renderMesh(Mesh{}, view);
  for (int y = 0; y < view.height; ++y) {
    for (int x = 0; x < view.width; x += 7) {
      ASSERT_LE(maxChannelDifference(skyOnly.pixel(x, y), expectedSky(view, y)), 1)
          << x << "," << y;
    }
  }

  view.drawContainer = true;
  const Image withFloor = renderer.renderMesh(Mesh{}, view);
  // The floor's centre lands where an independent projection puts it and is not sky there; a
  // point well above the tank stays sky.
  const Eigen::Vector2f floor = test::project(view, {0.0f, -1.0f, 0.0f});
  const int fx = int(floor.x()), fy = int(floor.y());
  ASSERT_GE(fy, 0);
  ASSERT_LT(fy, view.height);
  EXPECT_GT(maxChannelDifference(withFloor.pixel(fx, fy), expectedSky(view, fy)), 20);
  // Grey floor: its linear channels are within 15 % of each other (sky and water are blue).
  const Eigen::Vector3f floorChroma = chromaticity(linearOf(withFloor.pixel(fx, fy)));
  EXPECT_LT(floorChroma.maxCoeff() - floorChroma.minCoeff(), 0.05f);
  const Eigen::Vector2f above = test::project(view, {0.0f, 0.5f, 0.0f});
  EXPECT_LE(maxChannelDifference(withFloor.pixel(int(above.x()), int(above.y())),
                                 expectedSky(view, int(above.y()))),
            1);
}

TEST(RenderMesh, FloorCheckerShowsTwoShades) {
  // Ten squares across the tank: points at the centres of two neighbouring squares differ.
  View view = sphereView();
  Renderer renderer(view.width, view.height);
  const Image image = renderer.renderMesh(Mesh{}, view);
  const float cell = 1.6f / 10.0f;
  const Eigen::Vector2f p = test::project(view, {-0.8f + 4.5f * cell, -1.0f, -0.8f + 5.5f * cell});
  const Eigen::Vector2f q = test::project(view, {-0.8f + 5.5f * cell, -1.0f, -0.8f + 5.5f * cell});
  const float a = linearOf(image.pixel(int(p.x()), int(p.y()))).sum();
  const float b = linearOf(image.pixel(int(q.x()), int(q.y()))).sum();
  EXPECT_GT(std::max(a, b), 1.2f * std::min(a, b));
}

/// Axis-aligned box, faces counter-clockwise from outside, no normals (computed).
Mesh box(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  Mesh m;
  const auto quad = [&m](const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                         const Eigen::Vector3f& c, const Eigen::Vector3f& d) {
    const auto s = static_cast<std::uint32_t>(m.vertices.size());
    m.vertices.insert(m.vertices.end(), {a, b, c, d});
    m.triangles.push_back({s, s + 1, s + 2});
    m.triangles.push_back({s, s + 2, s + 3});
  };
  Eigen::Vector3f p[8];
  for (int i = 0; i < 8; ++i) {
    p[i] = {i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z()};
  }
  quad(p[0], p[2], p[3], p[1]);  // z = lo
  quad(p[4], p[5], p[7], p[6]);  // z = hi
  quad(p[0], p[4], p[6], p[2]);  // x = lo
  quad(p[1], p[3], p[7], p[5]);  // x = hi
  quad(p[0], p[1], p[5], p[4]);  // y = lo
  quad(p[2], p[6], p[7], p[3]);  // y = hi
  return m;
}

TEST(RenderMesh, WaterAgainstAWallDoesNotZFight) {
  // The default 3D dam break at t = 0: a water column touching the front wall (z = 0.3), seen
  // at an angle. The column's front face is flat, so neighbouring pixels inside it differ by at
  // most a level or two (Fresnel varies smoothly); if the faint glass wall and the water fought
  // for the same depth, stripes of glass would show through with jumps of several levels.
  View view;
  view.width = 480;
  view.height = 270;
  view.camera.position = {1.25f, 0.75f, 1.05f};
  view.camera.target = {0.4f, 0.1f, 0.15f};
  view.camera.fovYDegrees = 40.0f;
  view.containerMin = {0.0f, 0.0f, 0.0f};
  view.containerMax = {0.8f, 0.5f, 0.3f};
  // Opaque water: through transparent water the refracted checker floor would show real edges.
  view.look.absorption = false;
  Renderer renderer(view.width, view.height);
  const Image image = renderer.renderMesh(box({0.0f, 0.0f, 0.0f}, {0.2f, 0.4f, 0.3f}), view);
  int worst = 0;
  for (float x = 0.03f; x <= 0.17f; x += 0.005f) {
    for (float y = 0.03f; y <= 0.37f; y += 0.005f) {
      const Eigen::Vector2f p = test::project(view, {x, y, 0.3f});
      const std::uint8_t* here = image.pixel(int(p.x()), int(p.y()));
      for (const auto& [dx, dy] : {std::pair{1, 0}, {0, 1}}) {
        const std::uint8_t* next = image.pixel(int(p.x()) + dx, int(p.y()) + dy);
        for (int c = 0; c < 3; ++c)
          worst = std::max(worst, std::abs(here[c] - next[c]));
      }
    }
  }
  EXPECT_LE(worst, 2) << "largest step between neighbouring pixels on the wall-touching face";
}

TEST(RenderMesh, RepeatedRendersAreByteIdentical) {
  const View view = sphereView();
  const Mesh mesh = sphere();
  Renderer first(view.width, view.height);
  const Image a = first.renderMesh(mesh, view);
  const Image b = first.renderMesh(mesh, view);
  EXPECT_TRUE(a.rgb == b.rgb) << "same renderer, second frame differs";

  // A frame of another size in between reallocates the targets; the frame after must not
  // remember it.
  View small = view;
  small.width = 64;
  small.height = 48;
  const Image tiny = first.renderMesh(mesh, small);
  EXPECT_EQ(tiny.width, 64);
  EXPECT_EQ(tiny.height, 48);
  const Image c = first.renderMesh(mesh, view);
  EXPECT_TRUE(a.rgb == c.rgb) << "frame after a resize differs";

  Renderer second(view.width, view.height);
  const Image d = second.renderMesh(mesh, view);
  EXPECT_TRUE(a.rgb == d.rgb) << "second renderer differs";
}

TEST(RenderMesh, RendererMayMoveBetweenThreads) {
  // The context is released after every call, so a worker thread can render the next frame.
  const View view = sphereView();
  const Mesh mesh = sphere();
  Renderer renderer(view.width, view.height);
  const Image here = renderer.renderMesh(mesh, view);
  Image there;
  std::thread worker([&] { there = renderer.renderMesh(mesh, view); });
  worker.join();
  EXPECT_TRUE(here.rgb == there.rgb);
  EXPECT_TRUE(renderer.renderMesh(mesh, view).rgb == here.rgb);
}

TEST(RenderMesh, RendererStringNamesGlRendererAndVersion) {
  Renderer renderer(8, 8);
  const std::string s = renderer.rendererString();
  EXPECT_NE(s.find("OpenGL"), std::string::npos) << s;
  EXPECT_NE(s.find("Mesa"), std::string::npos) << s;
}

TEST(RenderMesh, BadInputsThrowTypedErrors) {
  Renderer renderer(32, 32);
  View view = sphereView();
  view.camera.target = view.camera.position;
  EXPECT_THROW(renderer.renderMesh(Mesh{}, view), InputError);
  view = sphereView();
  view.camera.up = {0.0f, 0.0f, 1.0f};  // parallel to the viewing direction
  EXPECT_THROW(renderer.renderMesh(Mesh{}, view), InputError);
  view = sphereView();
  Mesh broken = sphere();
  broken.triangles.push_back({0, 1, static_cast<std::uint32_t>(broken.vertices.size())});
  EXPECT_THROW(renderer.renderMesh(broken, view), Error);
  EXPECT_THROW(Renderer(0, 10), InputError);
}

}  // namespace
}  // namespace sluice::render
