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

#include "render/common/mesh.h"

namespace sluice::render {

/// Margin, in pixels, by which a triangle is widened before its coverage is tested: far above
/// the disagreement between this float transform and the GL's (llvmpipe snaps vertices to
/// 1/256 pixel; float rounding of the transform is about 1e-4 pixel at 2k pixels), so a
/// triangle that the GL rasterises to at least one fragment is never dropped.
inline constexpr float kSampleCullMargin = 1.0f / 32.0f;

/// One single-sampled target to cull for: its clip transform and size in pixels.
struct CullTarget {
  Eigen::Matrix4f viewProj = Eigen::Matrix4f::Identity();  ///< to clip coordinates
  int width = 0;                                           ///< pixels (the whole viewport)
  int height = 0;
};

/// Finds, for single-sampled targets, the triangles of a mesh that may cover the centre
/// (x + 0.5, y + 0.5) of one of a target's pixels. Keeps its scratch buffers between calls (one
/// per Renderer), so a frame does not fault in fresh pages.
class PixelCentreCuller {
 public:
  /// For each target t, appends to `outs[t]` the indices (three per triangle, input order kept)
  /// of the triangles that may cover one of its pixel centres. A triangle is dropped only when,
  /// widened by kSampleCullMargin, its bounding box holds no pixel centre inside the target, or
  /// each of the (at most four) centres in its box lies outside one of its edges. Triangles with
  /// a vertex on or behind the eye plane (w <= 0), nearly degenerate ones and large ones are
  /// kept. Both windings count (two-sided drawing). One parallel (oneTBB) pass over fixed blocks
  /// of triangles for all targets, so the result does not depend on the thread count. Indices
  /// must be in range (the caller checks); `outs` has one vector per target. A target larger
  /// than kMaxSize keeps every triangle.
  void cull(const std::vector<Eigen::Vector3f>& vertices, const TriangleList& triangles,
            const std::vector<CullTarget>& targets,
            const std::vector<std::vector<std::uint32_t>*>& outs);

  /// One target (see above).
  void cull(const std::vector<Eigen::Vector3f>& vertices, const TriangleList& triangles,
            const Eigen::Matrix4f& viewProj, int width, int height,
            std::vector<std::uint32_t>& out) {
    cull(vertices, triangles, {CullTarget{viewProj, width, height}}, {&out});
  }

  /// Per vertex and target: the range of pixel-centre columns and rows its widened position
  /// reaches (clamped to [-1, size]); a triangle's box of centres is the union of its vertices'
  /// ranges, since floor and ceil are monotonic. 16-bit, so the pass over the triangles reads 8
  /// bytes per corner; the window positions, needed only for the few triangles left for the
  /// edge test, are kept apart.
  struct Range {
    std::int16_t x0 = 0, x1 = 0, y0 = 0, y1 = 0;
  };

  /// Largest target side (pixels) culled for: the ranges are 16-bit. Larger targets keep every
  /// triangle.
  static constexpr int kMaxSize = 32766;

 private:
  std::vector<std::vector<Range>> mRanges;            ///< per target, per vertex
  std::vector<std::vector<Eigen::Vector2f>> mWindow;  ///< per target, per vertex (NaN: keep)
  std::vector<std::uint32_t> mKept;  ///< kept triangle ids, block by block, per target
  std::vector<std::size_t> mCount;   ///< kept per block and target, then prefix sums
};

}  // namespace sluice::render
