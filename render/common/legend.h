#pragma once
/// @file
/// A tiny built-in 5x7 bitmap font and the particle view's legend (a colour bar with its range
/// and a label), drawn straight into an Image so the text is the same on every machine.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <string>

#include "render/common/colormap.h"
#include "render/common/image.h"

namespace sluice::render {

/// Rows of a 5x7 glyph, top first; bit 4 is the leftmost column.
using Glyph = std::array<std::uint8_t, 7>;

/// Digits, '.', '-', '+', 'e', 'E', lower-case letters and the few symbols units need
/// ("/", "^", "(", ")", ":", "=", " "). Other characters draw as a hollow box.
inline const std::map<char, Glyph>& fontGlyphs() {
  static const std::map<char, Glyph> kGlyphs{
      {' ', {0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00}},
      {'(', {0x02, 0x04, 0x08, 0x08, 0x08, 0x04, 0x02}},
      {')', {0x08, 0x04, 0x02, 0x02, 0x02, 0x04, 0x08}},
      {'+', {0x00, 0x04, 0x04, 0x1f, 0x04, 0x04, 0x00}},
      {'-', {0x00, 0x00, 0x00, 0x1f, 0x00, 0x00, 0x00}},
      {'.', {0x00, 0x00, 0x00, 0x00, 0x00, 0x0c, 0x0c}},
      {'/', {0x00, 0x01, 0x02, 0x04, 0x08, 0x10, 0x00}},
      {'0', {0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e}},
      {'1', {0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e}},
      {'2', {0x0e, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1f}},
      {'3', {0x1f, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0e}},
      {'4', {0x02, 0x06, 0x0a, 0x12, 0x1f, 0x02, 0x02}},
      {'5', {0x1f, 0x10, 0x1e, 0x01, 0x01, 0x11, 0x0e}},
      {'6', {0x06, 0x08, 0x10, 0x1e, 0x11, 0x11, 0x0e}},
      {'7', {0x1f, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08}},
      {'8', {0x0e, 0x11, 0x11, 0x0e, 0x11, 0x11, 0x0e}},
      {'9', {0x0e, 0x11, 0x11, 0x0f, 0x01, 0x02, 0x0c}},
      {':', {0x00, 0x0c, 0x0c, 0x00, 0x0c, 0x0c, 0x00}},
      {'=', {0x00, 0x00, 0x1f, 0x00, 0x1f, 0x00, 0x00}},
      {'E', {0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x1f}},
      {'P', {0x1e, 0x11, 0x11, 0x1e, 0x10, 0x10, 0x10}},
      {'^', {0x04, 0x0a, 0x11, 0x00, 0x00, 0x00, 0x00}},
      {'a', {0x00, 0x00, 0x0e, 0x01, 0x0f, 0x11, 0x0f}},
      {'b', {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x1e}},
      {'c', {0x00, 0x00, 0x0e, 0x10, 0x10, 0x11, 0x0e}},
      {'d', {0x01, 0x01, 0x0d, 0x13, 0x11, 0x11, 0x0f}},
      {'e', {0x00, 0x00, 0x0e, 0x11, 0x1f, 0x10, 0x0e}},
      {'f', {0x06, 0x09, 0x08, 0x1c, 0x08, 0x08, 0x08}},
      {'g', {0x00, 0x0f, 0x11, 0x11, 0x0f, 0x01, 0x0e}},
      {'h', {0x10, 0x10, 0x16, 0x19, 0x11, 0x11, 0x11}},
      {'i', {0x04, 0x00, 0x0c, 0x04, 0x04, 0x04, 0x0e}},
      {'j', {0x02, 0x00, 0x06, 0x02, 0x02, 0x12, 0x0c}},
      {'k', {0x10, 0x10, 0x12, 0x14, 0x18, 0x14, 0x12}},
      {'l', {0x0c, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0e}},
      {'m', {0x00, 0x00, 0x1a, 0x15, 0x15, 0x11, 0x11}},
      {'n', {0x00, 0x00, 0x16, 0x19, 0x11, 0x11, 0x11}},
      {'o', {0x00, 0x00, 0x0e, 0x11, 0x11, 0x11, 0x0e}},
      {'p', {0x00, 0x00, 0x1e, 0x11, 0x1e, 0x10, 0x10}},
      {'q', {0x00, 0x00, 0x0d, 0x13, 0x0f, 0x01, 0x01}},
      {'r', {0x00, 0x00, 0x16, 0x19, 0x10, 0x10, 0x10}},
      {'s', {0x00, 0x00, 0x0e, 0x10, 0x0e, 0x01, 0x1e}},
      {'t', {0x08, 0x08, 0x1c, 0x08, 0x08, 0x09, 0x06}},
      {'u', {0x00, 0x00, 0x11, 0x11, 0x11, 0x13, 0x0d}},
      {'v', {0x00, 0x00, 0x11, 0x11, 0x11, 0x0a, 0x04}},
      {'w', {0x00, 0x00, 0x11, 0x11, 0x15, 0x15, 0x0a}},
      {'x', {0x00, 0x00, 0x11, 0x0a, 0x04, 0x0a, 0x11}},
      {'y', {0x00, 0x00, 0x11, 0x11, 0x0f, 0x01, 0x0e}},
      {'z', {0x00, 0x00, 0x1f, 0x02, 0x04, 0x08, 0x1f}},
  };
  return kGlyphs;
}

/// Width in pixels of `text` drawn at `scale` (6 columns per character: 5 + 1 gap).
inline int textWidth(const std::string& text, int scale) {
  return text.empty() ? 0 : (6 * static_cast<int>(text.size()) - 1) * scale;
}

/// Draws `text` with its top-left corner at (x, y), each font pixel a scale x scale block of the
/// sRGB colour `rgb`. Pixels outside the image are skipped.
inline void drawText(Image& image, int x, int y, const std::string& text, int scale,
                     const std::array<std::uint8_t, 3>& rgb) {
  static const Glyph kUnknown{0x1f, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1f};
  const auto& glyphs = fontGlyphs();
  for (std::size_t k = 0; k < text.size(); ++k) {
    const auto it = glyphs.find(text[k]);
    const Glyph& g = it == glyphs.end() ? kUnknown : it->second;
    const int x0 = x + static_cast<int>(k) * 6 * scale;
    for (int row = 0; row < 7; ++row) {
      for (int col = 0; col < 5; ++col) {
        if (!((g[row] >> (4 - col)) & 1)) continue;
        for (int dy = 0; dy < scale; ++dy) {
          for (int dx = 0; dx < scale; ++dx) {
            const int px = x0 + col * scale + dx, py = y + row * scale + dy;
            if (px < 0 || py < 0 || px >= image.width || py >= image.height) continue;
            std::uint8_t* p = image.pixel(px, py);
            p[0] = rgb[0];
            p[1] = rgb[1];
            p[2] = rgb[2];
          }
        }
      }
    }
  }
}

/// A legend number: 3 significant digits, "%.3g" style ("0.5", "1.23e+03", "-4e-05").
inline std::string legendNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

/// Where the legend of an image of the given size goes (pixels, top-left origin).
struct LegendLayout {
  int scale = 1;                                        ///< font pixel size
  int x = 0, y = 0;                                     ///< top-left of the panel
  int barX = 0, barY = 0, barWidth = 0, barHeight = 0;  ///< the colour bar
};

inline LegendLayout legendLayout(int width, int height) {
  LegendLayout l;
  l.scale = std::max(1, std::min(width, height) / 360);
  const int margin = 4 * l.scale;
  l.x = margin;
  l.y = margin;
  l.barWidth = std::max(16, width / 4);
  l.barHeight = 8 * l.scale;
  l.barX = l.x + margin;
  l.barY = l.y + margin + 9 * l.scale;  // below the label
  return l;
}

/// Draws the legend into the top-left corner: a dark translucent panel, the label, a horizontal
/// colour bar from the map's low end (left) to its high end (right), and the range's end values
/// under the bar's ends.
inline void drawLegend(Image& image, ColorMap map, double lo, double hi, const std::string& label) {
  const LegendLayout l = legendLayout(image.width, image.height);
  const int margin = 4 * l.scale;
  const std::string loText = legendNumber(lo), hiText = legendNumber(hi);
  const int panelW =
      std::max({l.barWidth + 2 * margin, textWidth(label, l.scale) + 2 * margin,
                textWidth(loText, l.scale) + textWidth(hiText, l.scale) + 3 * margin});
  const int panelH = (l.barY - l.y) + l.barHeight + 2 * margin + 8 * l.scale;
  for (int y = l.y; y < std::min(image.height, l.y + panelH); ++y) {
    for (int x = l.x; x < std::min(image.width, l.x + panelW); ++x) {
      std::uint8_t* p = image.pixel(x, y);
      for (int c = 0; c < 3; ++c)
        p[c] = static_cast<std::uint8_t>((p[c] + 3 * 20) / 4);  // 75 % dark grey, integer exact
    }
  }
  const std::array<std::uint8_t, 3> white{240, 240, 240};
  drawText(image, l.barX, l.y + margin, label, l.scale, white);
  for (int x = 0; x < l.barWidth; ++x) {
    const float t =
        l.barWidth > 1 ? static_cast<float>(x) / static_cast<float>(l.barWidth - 1) : 0.0f;
    const Eigen::Vector3f c = colorMapSrgb(map, t);
    for (int y = 0; y < l.barHeight; ++y) {
      const int px = l.barX + x, py = l.barY + y;
      if (px >= image.width || py >= image.height) continue;
      std::uint8_t* p = image.pixel(px, py);
      for (int k = 0; k < 3; ++k)
        p[k] = static_cast<std::uint8_t>(std::lround(255.0f * c[k]));
    }
  }
  const int textY = l.barY + l.barHeight + margin / 2;
  drawText(image, l.barX, textY, loText, l.scale, white);
  drawText(image, l.barX + l.barWidth - textWidth(hiText, l.scale), textY, hiText, l.scale, white);
}

}  // namespace sluice::render
