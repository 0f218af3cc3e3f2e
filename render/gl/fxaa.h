#pragma once
/// @file
/// FXAA (Lottes 2009, "FXAA", NVIDIA white paper; the structure of FXAA 3.11's quality path) on
/// an 8-bit sRGB image, on the CPU with oneTBB: the renderer's cheap anti-aliasing
/// (AntiAlias::Fxaa, docs/rendering.md).

#include "render/common/image.h"

namespace sluice::render {

/// FXAA thresholds (FXAA 3.11's "quality" defaults).
struct FxaaParams {
  /// A pixel is on an edge when the luma range of it and its four neighbours is at least
  /// max(edgeMin, edge x their largest luma) (luma of the sRGB-encoded values, 0..1).
  float edge = 0.125f;
  float edgeMin = 0.0312f;
  float subpixel = 0.75f;  ///< weight of the sub-pixel (lone bright or dark pixel) blend, 0..1
};

/// Anti-aliased copy of `image`. Pixels that are not on a luma edge keep their exact bytes. An
/// edge pixel is blended with its neighbour across the edge by a weight found from its position
/// along the edge span (searched up to 33.5 pixels each way for where the luma leaves the local
/// average), or by the sub-pixel term, whichever is larger. Each output pixel depends only on
/// the input, so the result is the same for any thread count.
Image fxaa(const Image& image, const FxaaParams& params = {});

}  // namespace sluice::render
