#pragma once
/// @file
/// Dropping, before a single-sampled draw, the triangles that cannot cover any pixel centre of
/// the target: they would give no fragment, so the image is unchanged, but llvmpipe would still
/// transform, set up and bin each one on the application thread. A fine mesh (about one
/// triangle per pixel, e.g. 1M triangles at 1280x720) is mostly such triangles.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace sluice::render {

/// Margin, in pixels, by which a triangle is widened before its coverage is tested: far above
/// the disagreement between this float transform and the GL's (llvmpipe snaps vertices to
/// 1/256 pixel; float rounding of the transform is about 1e-4 pixel at 2k pixels), so a
/// triangle that the GL rasterises to at least one fragment is never dropped.
inline constexpr float kSampleCullMargin = 1.0f / 32.0f;

/// Finds, for a single-sampled target, the triangles of a mesh that may cover the centre
/// (x + 0.5, y + 0.5) of one of its pixels. Keeps its scratch buffers between calls (one per
/// Renderer), so a frame does not fault in fresh pages.
class PixelCentreCuller {
 public:
  /// Appends to `out` the indices (three per triangle, input order kept) of the triangles that
  /// may cover a pixel centre of a width x height target under `viewProj` (clip coordinates; the
  /// viewport is the whole target). A triangle is dropped only when, widened by
  /// kSampleCullMargin, its bounding box holds no pixel centre inside the target, or each of the
  /// (at most four) centres in its box lies outside one of its edges. Triangles with a vertex on
  /// or behind the eye plane (w <= 0), nearly degenerate ones and large ones are kept. Both
  /// windings count (two-sided drawing). Parallel (oneTBB) over fixed blocks of triangles, so the
  /// result does not depend on the thread count. Indices must be in range (the caller checks).
  void cull(const std::vector<Eigen::Vector3f>& vertices,
            const std::vector<std::array<std::uint32_t, 3>>& triangles,
            const Eigen::Matrix4f& viewProj, int width, int height,
            std::vector<std::uint32_t>& out);

 private:
  std::vector<Eigen::Vector2f> mWindow;  ///< window position of each vertex (NaN: keep)
  std::vector<std::uint32_t> mKept;      ///< kept triangle ids, block by block
  std::vector<std::size_t> mCount;       ///< kept per block, then their prefix sums
};

}  // namespace sluice::render
