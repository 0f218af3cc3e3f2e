#pragma once
/// @file
/// Image comparison metrics (after pbrt-v4's imgtool diff and Wang et al. 2004's SSIM): used by
/// the golden-image tests and by `sluice diff`.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <vector>

#include "render/common/image.h"

namespace sluice::render {

/// Differences between two images, per 8-bit channel value.
struct ImageDiff {
  bool sameSize = false;            ///< false: the other fields are zero and meaningless
  int maxAbs = 0;                   ///< largest |a - b| over all channels, 0..255
  double meanAbs = 0.0;             ///< mean |a - b| over all channels, 0..255
  std::size_t differingPixels = 0;  ///< pixels where any channel differs by more than the threshold
  std::size_t pixels = 0;           ///< width * height
  /// Peak signal-to-noise ratio over all channels, dB: 10 log10(255^2 / MSE); +infinity for
  /// identical images.
  double psnr = 0.0;
  /// Mean structural similarity (Wang et al. 2004) of the luma, 1 for identical images; see
  /// ssimLuma for the window and constants.
  double ssim = 0.0;

  /// Fraction of pixels over the threshold, in [0, 1].
  double fractionOver() const {
    return pixels ? static_cast<double>(differingPixels) / static_cast<double>(pixels) : 0.0;
  }

  /// Identical within the given tolerances.
  bool within(int maxAbsTolerance, double meanAbsTolerance) const {
    return sameSize && maxAbs <= maxAbsTolerance && meanAbs <= meanAbsTolerance;
  }
};

/// Rec. 601 luma Y' = 0.299 R' + 0.587 G' + 0.114 B' of the sRGB-encoded values (0..255), as
/// SSIM is usually computed on the displayed (gamma-encoded) signal.
inline std::vector<double> lumaOf(const Image& image) {
  std::vector<double> y(static_cast<std::size_t>(image.width) * image.height);
  for (std::size_t i = 0; i < y.size(); ++i) {
    const std::uint8_t* p = &image.rgb[3 * i];
    y[i] = 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
  }
  return y;
}

/// Mean SSIM of two equally sized luma planes (0..255): Wang, Bovik, Sheikh & Simoncelli 2004,
/// "Image quality assessment: from error visibility to structural similarity", with their
/// standard parameters: an 11x11 circular-symmetric Gaussian window (sigma 1.5, normalised),
/// K1 = 0.01, K2 = 0.03, L = 255, evaluated at every position where the window lies fully inside
/// the image ("valid" region) and averaged. An image smaller than 11 pixels in either direction
/// uses one window over the whole image with uniform weights.
inline double ssimLuma(const std::vector<double>& a, const std::vector<double>& b, int width,
                       int height) {
  constexpr double kC1 = (0.01 * 255.0) * (0.01 * 255.0);
  constexpr double kC2 = (0.03 * 255.0) * (0.03 * 255.0);
  const auto ssimOf = [&](double ma, double mb, double vaa, double vbb, double vab) {
    return ((2.0 * ma * mb + kC1) * (2.0 * vab + kC2)) /
           ((ma * ma + mb * mb + kC1) * (vaa + vbb + kC2));
  };
  if (width <= 0 || height <= 0) return 1.0;
  constexpr int kWin = 11;
  if (width < kWin || height < kWin) {
    const double n = static_cast<double>(a.size());
    double ma = 0, mb = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      ma += a[i];
      mb += b[i];
    }
    ma /= n;
    mb /= n;
    double vaa = 0, vbb = 0, vab = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
      vaa += (a[i] - ma) * (a[i] - ma);
      vbb += (b[i] - mb) * (b[i] - mb);
      vab += (a[i] - ma) * (b[i] - mb);
    }
    return ssimOf(ma, mb, vaa / n, vbb / n, vab / n);
  }
  std::array<double, kWin> w{};
  double sum = 0.0;
  for (int i = 0; i < kWin; ++i) {
    const double x = i - kWin / 2;
    w[i] = std::exp(-x * x / (2.0 * 1.5 * 1.5));
    sum += w[i];
  }
  for (double& v : w)
    v /= sum;
  // Separable Gaussian of the five moment planes: horizontal pass into the valid columns, then
  // vertical into the valid rows.
  const int ow = width - kWin + 1, oh = height - kWin + 1;
  std::array<std::vector<double>, 5> h;
  for (auto& plane : h)
    plane.assign(static_cast<std::size_t>(ow) * height, 0.0);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < ow; ++x) {
      double s[5] = {0, 0, 0, 0, 0};
      for (int k = 0; k < kWin; ++k) {
        const std::size_t i = static_cast<std::size_t>(y) * width + x + k;
        const double va = a[i], vb = b[i];
        s[0] += w[k] * va;
        s[1] += w[k] * vb;
        s[2] += w[k] * va * va;
        s[3] += w[k] * vb * vb;
        s[4] += w[k] * va * vb;
      }
      for (int m = 0; m < 5; ++m)
        h[m][static_cast<std::size_t>(y) * ow + x] = s[m];
    }
  }
  double total = 0.0;
  for (int y = 0; y < oh; ++y) {
    for (int x = 0; x < ow; ++x) {
      double s[5] = {0, 0, 0, 0, 0};
      for (int k = 0; k < kWin; ++k) {
        const std::size_t i = static_cast<std::size_t>(y + k) * ow + x;
        for (int m = 0; m < 5; ++m)
          s[m] += w[k] * h[m][i];
      }
      total += ssimOf(s[0], s[1], s[2] - s[0] * s[0], s[3] - s[1] * s[1], s[4] - s[0] * s[1]);
    }
  }
  return total / (static_cast<double>(ow) * oh);
}

/// Compares a and b channel by channel; a pixel counts as differing when one of its channels
/// differs by more than `pixelThreshold`. `withSsim` = false skips the (slower) SSIM, leaving 0.
inline ImageDiff compareImages(const Image& a, const Image& b, int pixelThreshold = 0,
                               bool withSsim = true) {
  ImageDiff d;
  if (a.width != b.width || a.height != b.height || a.rgb.size() != b.rgb.size()) return d;
  d.sameSize = true;
  d.pixels = static_cast<std::size_t>(a.width) * a.height;
  if (a.rgb.empty()) {
    d.psnr = std::numeric_limits<double>::infinity();
    d.ssim = 1.0;
    return d;
  }
  std::uint64_t sum = 0, squares = 0;
  for (std::size_t p = 0; p < a.rgb.size(); p += 3) {
    int worst = 0;
    for (std::size_t c = 0; c < 3; ++c) {
      const int diff = std::abs(int(a.rgb[p + c]) - int(b.rgb[p + c]));
      sum += static_cast<std::uint64_t>(diff);
      squares += static_cast<std::uint64_t>(diff * diff);
      worst = std::max(worst, diff);
    }
    d.maxAbs = std::max(d.maxAbs, worst);
    if (worst > pixelThreshold) ++d.differingPixels;
  }
  const double n = static_cast<double>(a.rgb.size());
  d.meanAbs = static_cast<double>(sum) / n;
  const double mse = static_cast<double>(squares) / n;
  d.psnr = squares == 0 ? std::numeric_limits<double>::infinity()
                        : 10.0 * std::log10(255.0 * 255.0 / mse);
  if (withSsim) d.ssim = ssimLuma(lumaOf(a), lumaOf(b), a.width, a.height);
  return d;
}

/// Heat map of the differences: a pixel within the threshold shows a's luma dimmed to 30 % in
/// grey (context); a pixel over it is coloured by its largest channel difference d on a black
/// body ramp, red at d just over the threshold through yellow to white at d = 255.
inline Image diffHeatMap(const Image& a, const Image& b, int pixelThreshold) {
  Image out(a.width, a.height);
  if (a.width != b.width || a.height != b.height) return out;
  for (std::size_t p = 0; p < a.rgb.size(); p += 3) {
    int worst = 0;
    for (std::size_t c = 0; c < 3; ++c)
      worst = std::max(worst, std::abs(int(a.rgb[p + c]) - int(b.rgb[p + c])));
    if (worst <= pixelThreshold) {
      const double y = 0.299 * a.rgb[p] + 0.587 * a.rgb[p + 1] + 0.114 * a.rgb[p + 2];
      const auto g = static_cast<std::uint8_t>(std::lround(0.3 * y));
      out.rgb[p] = out.rgb[p + 1] = out.rgb[p + 2] = g;
      continue;
    }
    const double t =
        std::clamp((worst - pixelThreshold) / std::max(255.0 - pixelThreshold, 1.0), 0.0, 1.0);
    out.rgb[p] = static_cast<std::uint8_t>(std::lround(160 + 95 * std::min(1.0, 3 * t)));
    out.rgb[p + 1] =
        static_cast<std::uint8_t>(std::lround(255 * std::clamp(2 * t - 0.2, 0.0, 1.0)));
    out.rgb[p + 2] =
        static_cast<std::uint8_t>(std::lround(255 * std::clamp(2 * t - 1.0, 0.0, 1.0)));
  }
  return out;
}

}  // namespace sluice::render
