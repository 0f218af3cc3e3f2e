#pragma once
/// @file
/// Image comparison metrics (after pbrt-v4's imgtool diff): used by the golden-image tests and
/// available to `sluice diff`.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "render/common/image.h"

namespace sluice::render {

/// Differences between two images, per 8-bit channel value.
struct ImageDiff {
  bool sameSize = false;            ///< false: the other fields are zero and meaningless
  int maxAbs = 0;                   ///< largest |a - b| over all channels, 0..255
  double meanAbs = 0.0;             ///< mean |a - b| over all channels, 0..255
  std::size_t differingPixels = 0;  ///< pixels where any channel differs by more than the threshold

  /// Identical within the given tolerances.
  bool within(int maxAbsTolerance, double meanAbsTolerance) const {
    return sameSize && maxAbs <= maxAbsTolerance && meanAbs <= meanAbsTolerance;
  }
};

/// Compares a and b channel by channel; a pixel counts as differing when one of its channels
/// differs by more than `pixelThreshold`.
inline ImageDiff compareImages(const Image& a, const Image& b, int pixelThreshold = 0) {
  ImageDiff d;
  if (a.width != b.width || a.height != b.height || a.rgb.size() != b.rgb.size()) return d;
  d.sameSize = true;
  if (a.rgb.empty()) return d;
  std::uint64_t sum = 0;
  for (std::size_t p = 0; p < a.rgb.size(); p += 3) {
    int worst = 0;
    for (std::size_t c = 0; c < 3; ++c) {
      const int diff = std::abs(int(a.rgb[p + c]) - int(b.rgb[p + c]));
      sum += static_cast<std::uint64_t>(diff);
      worst = std::max(worst, diff);
    }
    d.maxAbs = std::max(d.maxAbs, worst);
    if (worst > pixelThreshold) ++d.differingPixels;
  }
  d.meanAbs = static_cast<double>(sum) / static_cast<double>(a.rgb.size());
  return d;
}

}  // namespace sluice::render
