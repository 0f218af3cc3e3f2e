#pragma once
/// @file
/// Scalar fields of a particle frame for the particle view: speed, pressure, density and
/// vorticity. Vorticity is computed here from the frame's velocities (the solver does not carry
/// it), so the renderer stays free of the simulation.

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace sluice::render {

enum class ParticleField : int { Speed = 0, Pressure = 1, Density = 2, Vorticity = 3 };

/// Names accepted by parseParticleField, in enum order.
inline std::vector<std::string> particleFieldNames() {
  return {"speed", "pressure", "density", "vorticity"};
}

inline std::optional<ParticleField> parseParticleField(std::string_view name) {
  const auto names = particleFieldNames();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<ParticleField>(i);
  return std::nullopt;
}

/// Legend label: the field's name and SI unit, e.g. "speed m/s".
inline std::string particleFieldLabel(ParticleField f) {
  switch (f) {
    case ParticleField::Speed:
      return "speed m/s";
    case ParticleField::Pressure:
      return "pressure Pa";
    case ParticleField::Density:
      return "density kg/m^3";
    case ParticleField::Vorticity:
      return "vorticity 1/s";
  }
  return "";
}

/// |v| per particle, m/s.
inline std::vector<float> speeds(const std::vector<Eigen::Vector3f>& velocities) {
  std::vector<float> out(velocities.size());
  for (std::size_t i = 0; i < velocities.size(); ++i)
    out[i] = velocities[i].norm();
  return out;
}

/// Vorticity w = curl v per particle, 1/s: in 2D the signed z component (positive
/// counter-clockwise seen from +z), in 3D the magnitude |w|.
///
/// The velocity gradient is the SPH estimate sum_j V_j (v_j - v_i) (x) grad_i W_ij with
/// V_j = m / rho_j and Monaghan's cubic spline (support 2h), premultiplied by the inverse of
/// the kernel-gradient correction matrix L_i = (sum_j V_j (x_j - x_i) (x) grad_i W_ij)^-1
/// (Bonet & Lok 1999), which makes the estimate exact for linear velocity fields even where the
/// kernel support is truncated (free surface, walls: the frame has no boundary particles).
/// Where L_i is near singular (fewer than dimension + 1 non-coplanar neighbours) the plain sum
/// is used. `densities` may be empty (restDensity is used). Neighbours come from a uniform grid
/// of cell size 2h; the result does not depend on particle order beyond float rounding.
inline std::vector<float> vorticity(const std::vector<Eigen::Vector3f>& positions,
                                    const std::vector<Eigen::Vector3f>& velocities,
                                    const std::vector<float>& densities, double particleMass,
                                    double restDensity, double smoothingLength, int dimension) {
  const std::size_t n = positions.size();
  std::vector<float> out(n, 0.0f);
  if (n == 0 || !(smoothingLength > 0.0)) return out;
  const int d = dimension == 2 ? 2 : 3;
  const double h = smoothingLength, support = 2.0 * h;
  const double sigma = d == 2 ? 10.0 / (7.0 * M_PI * h * h) : 1.0 / (M_PI * h * h * h);
  const auto key = [&](const Eigen::Vector3f& p, int dx, int dy, int dz) {
    const auto c = [&](float x, int o) {
      return static_cast<std::int64_t>(std::floor(x / support)) + o;
    };
    return (c(p.x(), dx) * 73856093) ^ (c(p.y(), dy) * 19349663) ^ (c(p.z(), dz) * 83492791);
  };
  std::unordered_map<std::int64_t, std::vector<std::uint32_t>> grid;
  grid.reserve(n / 4 + 1);
  for (std::size_t i = 0; i < n; ++i)
    grid[key(positions[i], 0, 0, 0)].push_back(static_cast<std::uint32_t>(i));
  const auto cellOf = [&](const Eigen::Vector3f& p) {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() / support)),
                           static_cast<int>(std::floor(p.y() / support)),
                           static_cast<int>(std::floor(p.z() / support)));
  };
  const int zRange = d == 2 ? 0 : 1;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d xi = positions[i].cast<double>();
    const Eigen::Vector3d vi = velocities[i].cast<double>();
    Eigen::Matrix3d a = Eigen::Matrix3d::Zero();  // sum V (grad W) (x_j - x_i)^T
    Eigen::Matrix3d b = Eigen::Matrix3d::Zero();  // sum V (grad W) (v_j - v_i)^T
    const Eigen::Vector3i ci = cellOf(positions[i]);
    for (int dz = -zRange; dz <= zRange; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const auto it = grid.find(key(positions[i], dx, dy, dz));
          if (it == grid.end()) continue;
          for (std::uint32_t j : it->second) {
            if (j == i || cellOf(positions[j]) != ci + Eigen::Vector3i(dx, dy, dz)) continue;
            const Eigen::Vector3d r = xi - positions[j].cast<double>();
            const double dist = r.norm();
            if (!(dist > 0.0) || dist >= support) continue;
            const double q = dist / h;
            const double dwdq = q < 1.0 ? -3.0 * q + 2.25 * q * q : -0.75 * (2.0 - q) * (2.0 - q);
            const Eigen::Vector3d grad = (sigma * dwdq / h / dist) * r;
            const double rho = j < densities.size() && densities[j] > 0.0f
                                   ? static_cast<double>(densities[j])
                                   : restDensity;
            const double volume = particleMass / rho;
            a += volume * grad * (-r).transpose();
            b += volume * grad * (velocities[j].cast<double>() - vi).transpose();
          }
        }
      }
    }
    // b = a J^T for a linear field v_j - v_i = J (x_j - x_i).
    Eigen::Matrix3d jt = b;
    if (d == 2) {
      const Eigen::Matrix2d a2 = a.topLeftCorner<2, 2>();
      if (std::abs(a2.determinant()) > 1e-3)
        jt.topLeftCorner<2, 2>() = a2.inverse() * b.topLeftCorner<2, 2>();
    } else if (std::abs(a.determinant()) > 1e-3) {
      jt = a.inverse() * b;
    }
    const Eigen::Matrix3d j = jt.transpose();  // j(c, k) = d v_c / d x_k
    const Eigen::Vector3d w(j(2, 1) - j(1, 2), j(0, 2) - j(2, 0), j(1, 0) - j(0, 1));
    out[i] = static_cast<float>(d == 2 ? w.z() : w.norm());
  }
  return out;
}

/// Smallest and largest finite value ({0, 1} for none; widened to a non-empty range when all
/// values are equal, so a colour map can always be applied).
inline std::pair<float, float> finiteRange(const std::vector<float>& values) {
  float lo = INFINITY, hi = -INFINITY;
  for (float v : values) {
    if (!std::isfinite(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (!(lo <= hi)) return {0.0f, 1.0f};
  if (!(hi > lo)) {
    const float pad = std::max(std::abs(lo) * 1e-3f, 1e-6f);
    return {lo - pad, hi + pad};
  }
  return {lo, hi};
}

}  // namespace sluice::render
