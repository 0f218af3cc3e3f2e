#pragma once
/// @file
/// Animated cameras: fixed, orbit, or a keyframed path, evaluated at a frame's time.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <vector>

#include "render/gl/renderer.h"

namespace sluice::render {

/// One key of a camera path.
struct CameraKey {
  double time = 0.0;  ///< s
  Eigen::Vector3f position{0.0f, 1.0f, 3.0f};
  Eigen::Vector3f target{0.0f, 0.0f, 0.0f};
  float fovYDegrees = 40.0f;
};

/// How a camera moves over the run.
struct CameraAnimation {
  enum class Mode { Fixed, Orbit, Path };
  Mode mode = Mode::Fixed;

  // Orbit: the eye circles the vertical axis through `orbitCentre` at `orbitRadius`, at height
  // orbitCentre.y + orbitHeight, looking at orbitCentre; angle (degrees, from +z towards +x) =
  // orbitStartDegrees + orbitDegreesPerSecond * t.
  Eigen::Vector3f orbitCentre{0.0f, 0.0f, 0.0f};
  float orbitRadius = 2.0f;
  float orbitHeight = 1.0f;
  float orbitDegreesPerSecond = 36.0f;
  float orbitStartDegrees = 0.0f;

  // Path: keys sorted by time (strictly increasing); before the first key the first holds,
  // after the last the last. `smooth`: Catmull-Rom through the keys (C1, passes every key),
  // with the time parameter eased by the key spacing; otherwise piecewise linear.
  std::vector<CameraKey> keys;
  bool smooth = true;

  /// The camera at simulated time t; `base` supplies up (and everything in Fixed mode).
  Camera at(double t, const Camera& base) const {
    Camera c = base;
    if (mode == Mode::Orbit) {
      const double a = (orbitStartDegrees + orbitDegreesPerSecond * t) * M_PI / 180.0;
      c.target = orbitCentre;
      c.position =
          orbitCentre + Eigen::Vector3f(static_cast<float>(orbitRadius * std::sin(a)), orbitHeight,
                                        static_cast<float>(orbitRadius * std::cos(a)));
    } else if (mode == Mode::Path && !keys.empty()) {
      if (t <= keys.front().time || keys.size() == 1) return withKey(c, keys.front());
      if (t >= keys.back().time) return withKey(c, keys.back());
      std::size_t i = 0;
      while (i + 2 < keys.size() && t >= keys[i + 1].time)
        ++i;
      const CameraKey& k1 = keys[i];
      const CameraKey& k2 = keys[i + 1];
      const float u = static_cast<float>((t - k1.time) / (k2.time - k1.time));
      if (!smooth) {
        c.position = k1.position + u * (k2.position - k1.position);
        c.target = k1.target + u * (k2.target - k1.target);
        c.fovYDegrees = k1.fovYDegrees + u * (k2.fovYDegrees - k1.fovYDegrees);
        return c;
      }
      const CameraKey& k0 = i > 0 ? keys[i - 1] : k1;
      const CameraKey& k3 = i + 2 < keys.size() ? keys[i + 2] : k2;
      c.position = catmullRom(k0.position, k1.position, k2.position, k3.position, u);
      c.target = catmullRom(k0.target, k1.target, k2.target, k3.target, u);
      c.fovYDegrees = catmullRom(Eigen::Matrix<float, 1, 1>(k0.fovYDegrees),
                                 Eigen::Matrix<float, 1, 1>(k1.fovYDegrees),
                                 Eigen::Matrix<float, 1, 1>(k2.fovYDegrees),
                                 Eigen::Matrix<float, 1, 1>(k3.fovYDegrees), u)(0);
    }
    return c;
  }

 private:
  static Camera withKey(Camera c, const CameraKey& k) {
    c.position = k.position;
    c.target = k.target;
    c.fovYDegrees = k.fovYDegrees;
    return c;
  }
  /// Uniform Catmull-Rom spline between p1 (u = 0) and p2 (u = 1) (Catmull & Rom 1974); an end
  /// segment repeats its end key, which keeps the tangent finite there.
  template <class V>
  static V catmullRom(const V& p0, const V& p1, const V& p2, const V& p3, float u) {
    const float u2 = u * u, u3 = u2 * u;
    return 0.5f * ((2.0f * p1) + (-p0 + p2) * u + (2.0f * p0 - 5.0f * p1 + 4.0f * p2 - p3) * u2 +
                   (-p0 + 3.0f * p1 - 3.0f * p2 + p3) * u3);
  }
};

}  // namespace sluice::render
