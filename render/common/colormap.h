#pragma once
/// @file
/// Named colour maps for the particle view and its legend.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace sluice::render {

enum class ColorMap : int {
  Viridis = 0,   ///< perceptually uniform, dark blue to yellow (van der Walt & Smith, matplotlib)
  Coolwarm = 1,  ///< diverging blue-grey-red (Moreland 2009), for signed fields
  Gray = 2,      ///< black to white
};

/// The names accepted by parseColorMap, in enum order.
inline std::vector<std::string> colorMapNames() {
  return {"viridis", "coolwarm", "gray"};
}

inline std::optional<ColorMap> parseColorMap(std::string_view name) {
  const auto names = colorMapNames();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<ColorMap>(i);
  return std::nullopt;
}

/// sRGB-encoded colour (components in [0, 1]) of the map at t in [0, 1] (clamped; NaN gives
/// the low end). Piecewise linear between nine published control points in sRGB, as
/// matplotlib's ListedColormap interpolates: viridis' nine-colour table (#440154 ... #fde725)
/// and Moreland's (2009) coolwarm table at 1/8 steps.
inline Eigen::Vector3f colorMapSrgb(ColorMap map, float t) {
  static constexpr std::array<std::array<unsigned char, 3>, 9> kViridis{{{0x44, 0x01, 0x54},
                                                                         {0x47, 0x2d, 0x7b},
                                                                         {0x3b, 0x52, 0x8b},
                                                                         {0x2c, 0x72, 0x8e},
                                                                         {0x21, 0x91, 0x8c},
                                                                         {0x28, 0xae, 0x80},
                                                                         {0x5e, 0xc9, 0x62},
                                                                         {0xad, 0xdc, 0x30},
                                                                         {0xfd, 0xe7, 0x25}}};
  static constexpr std::array<std::array<unsigned char, 3>, 9> kCoolwarm{{{59, 76, 192},
                                                                          {98, 130, 234},
                                                                          {141, 176, 254},
                                                                          {184, 208, 249},
                                                                          {221, 221, 221},
                                                                          {245, 196, 173},
                                                                          {244, 154, 123},
                                                                          {222, 96, 77},
                                                                          {180, 4, 38}}};
  if (!(t >= 0.0f)) t = 0.0f;  // also NaN
  t = std::min(t, 1.0f);
  if (map == ColorMap::Gray) return Eigen::Vector3f::Constant(t);
  const auto& table = map == ColorMap::Coolwarm ? kCoolwarm : kViridis;
  const float x = t * 8.0f;
  const int i = std::min(static_cast<int>(x), 7);
  const float f = x - static_cast<float>(i);
  Eigen::Vector3f out;
  for (int c = 0; c < 3; ++c)
    out[c] = ((1.0f - f) * table[i][c] + f * table[i + 1][c]) / 255.0f;
  return out;
}

/// IEC 61966-2-1 decoding of one sRGB-encoded component in [0, 1].
inline float srgbToLinear(float c) {
  return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f);
}

}  // namespace sluice::render
