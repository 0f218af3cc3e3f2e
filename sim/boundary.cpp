#include "sim/boundary.h"

#include "sim/format.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <unordered_set>

namespace sluice::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string fmt(double v) {
  return formatNumber(v);
}

std::string fmtVec(const Eigen::Vector3d& v, int dim) {
  return formatVector(v, dim);
}

/// The ramp factor (1 - cos(pi t / T)) / 2 on [0, T] and its derivative.
void rampOf(double ramp, double t, double& f, double& df) {
  if (!(ramp > 0.0) || t >= ramp) {
    f = 1.0;
    df = 0.0;
  } else if (t <= 0.0) {
    f = 0.0;
    df = 0.0;
  } else {
    f = 0.5 * (1.0 - std::cos(kPi * t / ramp));
    df = 0.5 * kPi / ramp * std::sin(kPi * t / ramp);
  }
}

/// Distance from a point to an axis-aligned box in the first `dim` axes (0 inside).
double distanceToBox(const Eigen::Vector3d& x, const Box& b, int dim) {
  double s = 0.0;
  for (int d = 0; d < dim; ++d) {
    const double e = std::max({b.min[d] - x[d], 0.0, x[d] - b.max[d]});
    s += e * e;
  }
  return std::sqrt(s);
}

bool boxesOverlap(const Box& a, const Box& b, int dim, double tol) {
  for (int d = 0; d < dim; ++d) {
    if (!(a.min[d] < b.max[d] - tol && b.min[d] < a.max[d] - tol)) return false;
  }
  return true;
}

/// Bounds of the body's rest bounds under `pose` (the eight corners transformed).
Box posedBounds(const Box& rest, const RigidPose& pose, int dim) {
  Box out;
  out.min.setConstant(std::numeric_limits<double>::infinity());
  out.max.setConstant(-std::numeric_limits<double>::infinity());
  for (int c = 0; c < 8; ++c) {
    Eigen::Vector3d x;
    for (int d = 0; d < 3; ++d)
      x[d] = (c >> d) & 1 ? rest.max[d] : rest.min[d];
    const Eigen::Vector3d y = pose.apply(x);
    out.min = out.min.cwiseMin(y);
    out.max = out.max.cwiseMax(y);
  }
  if (dim == 2) {
    out.min.z() = 0.0;
    out.max.z() = 0.0;
  }
  return out;
}

}  // namespace

void Motion::at(double t, double& value, double& rate) const {
  value = 0.0;
  rate = 0.0;
  if (type == MotionType::None) return;
  if (!times.empty()) {
    if (t <= times.front()) {
      value = displacements.front();
      return;
    }
    if (t >= times.back()) {
      value = displacements.back();
      return;
    }
    const auto it = std::upper_bound(times.begin(), times.end(), t);
    const std::size_t k = static_cast<std::size_t>(it - times.begin());
    const double t0 = times[k - 1], t1 = times[k];
    const double s0 = displacements[k - 1], s1 = displacements[k];
    rate = (s1 - s0) / (t1 - t0);
    value = s0 + rate * (t - t0);
    return;
  }
  double f = 1.0, df = 0.0;
  rampOf(ramp, t, f, df);
  const double w = 2.0 * kPi / period;
  const double s = std::sin(w * t + phase), c = std::cos(w * t + phase);
  value = amplitude * f * s;
  rate = amplitude * (df * s + f * w * c);
}

void Motion::range(double& lo, double& hi) const {
  lo = 0.0;
  hi = 0.0;
  if (type == MotionType::None) return;
  if (!times.empty()) {
    lo = *std::min_element(displacements.begin(), displacements.end());
    hi = *std::max_element(displacements.begin(), displacements.end());
    return;
  }
  lo = -std::abs(amplitude);
  hi = std::abs(amplitude);
  // Without a ramp, the phase decides the value at t = 0, which is within the same bounds.
}

RigidPose poseAt(const Motion& motion, double t) {
  RigidPose pose;
  if (motion.type == MotionType::None) return pose;
  double s = 0.0, ds = 0.0;
  motion.at(t, s, ds);
  if (motion.type == MotionType::Piston) {
    pose.translation = s * motion.axis;
    pose.velocity = ds * motion.axis;
  } else {
    pose.pivot = motion.hinge;
    pose.rotation = Eigen::AngleAxisd(s, motion.axis).toRotationMatrix();
    pose.omega = ds * motion.axis;
  }
  return pose;
}

double Obstacle::signedDistance(const Eigen::Vector3d& x, int dimension) const {
  switch (shape) {
    case ObstacleShape::Box: {
      double outside = 0.0, inside = -std::numeric_limits<double>::infinity();
      for (int d = 0; d < dimension; ++d) {
        const double c = 0.5 * (box.min[d] + box.max[d]);
        const double q = std::abs(x[d] - c) - 0.5 * (box.max[d] - box.min[d]);
        outside += q > 0.0 ? q * q : 0.0;
        inside = std::max(inside, q);
      }
      return std::sqrt(outside) + std::min(inside, 0.0);
    }
    case ObstacleShape::Sphere: {
      double s = 0.0;
      for (int d = 0; d < dimension; ++d)
        s += (x[d] - centre[d]) * (x[d] - centre[d]);
      return std::sqrt(s) - radius;
    }
    case ObstacleShape::Cylinder: {
      double s = 0.0;
      for (int d = 0; d < 3; ++d) {
        if (d != axis) s += (x[d] - centre[d]) * (x[d] - centre[d]);
      }
      const double radial = std::sqrt(s) - radius;
      const double axial = std::abs(x[axis] - centre[axis]) - 0.5 * length;
      const double outside = std::hypot(std::max(radial, 0.0), std::max(axial, 0.0));
      return outside + std::min(std::max(radial, axial), 0.0);
    }
  }
  return 0.0;
}

Box Obstacle::bounds(int dimension) const {
  Box b;
  switch (shape) {
    case ObstacleShape::Box:
      b = box;
      break;
    case ObstacleShape::Sphere:
      b.min = centre - Eigen::Vector3d::Constant(radius);
      b.max = centre + Eigen::Vector3d::Constant(radius);
      break;
    case ObstacleShape::Cylinder:
      b.min = centre - Eigen::Vector3d::Constant(radius);
      b.max = centre + Eigen::Vector3d::Constant(radius);
      b.min[axis] = centre[axis] - 0.5 * length;
      b.max[axis] = centre[axis] + 0.5 * length;
      break;
  }
  if (dimension == 2) {
    b.min.z() = 0.0;
    b.max.z() = 0.0;
  }
  return b;
}

ObstacleParticles obstacleParticles(const std::vector<Obstacle>& obstacles, const Box& container,
                                    double spacing, int layers, int dimension) {
  ObstacleParticles out;
  // Static obstacles that overlap share lattice points: keep each point once, so that no two
  // boundary particles coincide (a doubled particle would double the wall's push there).
  std::unordered_set<std::uint64_t> taken;
  const double depth = layers * spacing;
  const double tol = 1e-9 * spacing;
  for (std::size_t k = 0; k < obstacles.size(); ++k) {
    const Obstacle& o = obstacles[k];
    const bool moving = o.motion.type != MotionType::None;
    const Box b = o.bounds(dimension);
    std::array<long long, 3> lo{0, 0, 0}, hi{0, 0, 0};
    for (int d = 0; d < dimension; ++d) {
      lo[d] = static_cast<long long>(std::floor((b.min[d] - container.min[d]) / spacing - 0.5));
      hi[d] = static_cast<long long>(std::ceil((b.max[d] - container.min[d]) / spacing - 0.5));
    }
    for (long long kz = lo[2]; kz <= hi[2]; ++kz) {
      for (long long j = lo[1]; j <= hi[1]; ++j) {
        for (long long i = lo[0]; i <= hi[0]; ++i) {
          const long long idx[3] = {i, j, kz};
          Eigen::Vector3d x = Eigen::Vector3d::Zero();
          for (int d = 0; d < dimension; ++d)
            x[d] = container.min[d] + (static_cast<double>(idx[d]) + 0.5) * spacing;
          const double sd = o.signedDistance(x, dimension);
          if (!(sd <= tol && sd > -depth + tol)) continue;
          if (!moving) {
            // 21 bits per axis with an offset: lattices up to a million points per axis.
            const auto key = (static_cast<std::uint64_t>(i + (1 << 20)) << 42) |
                             (static_cast<std::uint64_t>(j + (1 << 20)) << 21) |
                             static_cast<std::uint64_t>(kz + (1 << 20));
            if (!taken.insert(key).second) continue;
          }
          out.positions.push_back(x);
          out.body.push_back(static_cast<int>(k));
        }
      }
    }
  }
  return out;
}

void validateObstacles(const std::vector<Obstacle>& obstacles, const Box& container,
                       const std::vector<Box>& fluid, double spacing, int dimension,
                       std::vector<std::string>& errors) {
  const int dim = dimension == 2 ? 2 : 3;
  auto add = [&](const std::string& path, const std::string& what) {
    errors.push_back(path + ": " + what);
  };
  const bool spacingOk = spacing > 0.0 && std::isfinite(spacing);
  const double scale = (container.max - container.min).head(dim).norm();
  const double tol = 1e-9 * (std::isfinite(scale) ? scale : 1.0);
  for (std::size_t k = 0; k < obstacles.size(); ++k) {
    const Obstacle& o = obstacles[k];
    const std::string path = "/obstacles/" + std::to_string(k);
    bool shapeOk = true;
    auto atLeastSpacing = [&](const std::string& key, double v) {
      if (!(v > 0.0) || !std::isfinite(v)) {
        add(path + "/" + key, "must be > 0, got " + fmt(v));
        shapeOk = false;
      } else if (spacingOk && v < spacing * (1.0 - 1e-9)) {
        add(path + "/" + key, "must be at least the particle spacing " + fmt(spacing) +
                                  " m (a thinner body has no boundary particles), got " + fmt(v));
        shapeOk = false;
      }
    };
    switch (o.shape) {
      case ObstacleShape::Box:
        for (int d = 0; d < dim && shapeOk; ++d) {
          if (!std::isfinite(o.box.min[d]) || !std::isfinite(o.box.max[d])) {
            add(path, "must be finite");
            shapeOk = false;
          } else if (!(o.box.max[d] > o.box.min[d])) {
            add(path + "/max", "must be greater than " + path + "/min in every axis, got min " +
                                   fmtVec(o.box.min, dim) + ", max " + fmtVec(o.box.max, dim));
            shapeOk = false;
          } else {
            atLeastSpacing("max", o.box.max[d] - o.box.min[d]);
          }
        }
        break;
      case ObstacleShape::Cylinder:
        if (dim == 2) {
          add(path + "/shape", "a cylinder needs a 3D scene; in 2D a 'sphere' is a disc");
          shapeOk = false;
          break;
        }
        atLeastSpacing("length", o.length);
        [[fallthrough]];
      case ObstacleShape::Sphere:
        if (!o.centre.head(dim).allFinite()) {
          add(path + "/center", "must be finite");
          shapeOk = false;
        }
        atLeastSpacing("radius", 2.0 * o.radius);
        break;
    }
    // Motion parameters.
    const Motion& m = o.motion;
    bool motionOk = true;
    if (m.type != MotionType::None) {
      const std::string mp = path + "/motion";
      // A piston moves in the plane of a 2D scene; a 2D flap turns about z.
      const double axisNorm = m.type == MotionType::Flap ? m.axis.norm() : m.axis.head(dim).norm();
      if (!(axisNorm > 0.0) || !m.axis.allFinite()) {
        add(mp + "/axis", "must be a non-zero vector");
        motionOk = false;
      } else if (dim == 2 && m.type == MotionType::Flap && m.axis.head(2).norm() > 0.0) {
        add(mp + "/axis", "a 2D flap turns about z");
        motionOk = false;
      }
      if (!(m.period > 0.0) || !std::isfinite(m.period)) {
        add(mp + "/period", "must be > 0, got " + fmt(m.period));
        motionOk = false;
      }
      if (!(m.ramp >= 0.0) || !std::isfinite(m.ramp)) {
        add(mp + "/ramp", "must be >= 0, got " + fmt(m.ramp));
        motionOk = false;
      }
      if (!std::isfinite(m.amplitude) || !std::isfinite(m.phase)) {
        add(mp, "amplitude and phase must be finite");
        motionOk = false;
      }
      if (m.type == MotionType::Flap && !(std::abs(m.amplitude) <= 0.5 * kPi)) {
        add(mp + "/amplitude",
            "a flap turns at most 90 degrees either way, got " + fmt(m.amplitude * 180.0 / kPi));
        motionOk = false;
      }
      if (m.type == MotionType::Flap && !m.hinge.head(dim).allFinite()) {
        add(mp + "/hinge", "must be finite");
        motionOk = false;
      }
      if (m.times.size() != m.displacements.size()) {
        add(mp + "/displacements", "needs one value per entry of times (" +
                                       std::to_string(m.times.size()) + "), got " +
                                       std::to_string(m.displacements.size()));
        motionOk = false;
      } else if (!m.times.empty()) {
        if (m.type != MotionType::Piston) {
          add(mp + "/times", "a time series drives a piston only");
          motionOk = false;
        }
        if (m.times.size() < 2) {
          add(mp + "/times", "needs at least two samples");
          motionOk = false;
        }
        for (std::size_t i = 0; i < m.times.size(); ++i) {
          if (!std::isfinite(m.times[i]) || !std::isfinite(m.displacements[i]) ||
              (i > 0 && !(m.times[i] > m.times[i - 1]))) {
            add(mp + "/times",
                "must be finite and strictly increasing (with finite displacements)");
            motionOk = false;
            break;
          }
        }
      }
    }
    if (!shapeOk || !motionOk) continue;

    // Reach: inside the container over the whole motion (the body frame's bounds at the extreme
    // strokes; a flap is sampled every degree of its swing).
    const Box rest = o.bounds(dim);
    Box reach;
    reach.min.setConstant(std::numeric_limits<double>::infinity());
    reach.max.setConstant(-std::numeric_limits<double>::infinity());
    auto include = [&](const Box& b) {
      reach.min = reach.min.cwiseMin(b.min);
      reach.max = reach.max.cwiseMax(b.max);
    };
    if (m.type == MotionType::None) {
      include(rest);
    } else {
      double lo = 0.0, hi = 0.0;
      m.range(lo, hi);
      const int samples = m.type == MotionType::Flap
                              ? std::max(2, static_cast<int>((hi - lo) * 180.0 / kPi) + 2)
                              : 2;
      for (int s = 0; s < samples; ++s) {
        const double v = lo + (hi - lo) * s / (samples - 1);
        RigidPose pose;
        if (m.type == MotionType::Piston) {
          pose.translation = v * m.axis;
        } else {
          pose.pivot = m.hinge;
          pose.rotation = Eigen::AngleAxisd(v, m.axis).toRotationMatrix();
        }
        include(posedBounds(rest, pose, dim));
      }
    }
    // A body may dip into the walls by up to one spacing (a flap hinged at the floor turns its
    // lower corners into it); its particles then overlap the wall's outer layers harmlessly.
    // The top is open, but a body above the walls would stand in nothing: bounded too.
    const double reachTol = tol + (spacingOk ? spacing : 0.0);
    bool inside = true;
    for (int d = 0; d < dim; ++d) {
      inside = inside && reach.min[d] >= container.min[d] - reachTol &&
               reach.max[d] <= container.max[d] + reachTol;
    }
    if (!inside) {
      add(path, std::string(m.type == MotionType::None ? "extends" : "moves") +
                    " outside the container " + fmtVec(container.min, dim) + " - " +
                    fmtVec(container.max, dim) + ": its " +
                    (m.type == MotionType::None ? "bounds are " : "reach is ") +
                    fmtVec(reach.min, dim) + " - " + fmtVec(reach.max, dim));
    }

    // No fluid inside the body at t = 0. Exact for static shapes; a moving body is checked with
    // its bounds at the pose of t = 0.
    const RigidPose pose0 = poseAt(m, 0.0);
    const bool posed = m.type != MotionType::None &&
                       (!pose0.rotation.isIdentity(0.0) || pose0.translation.norm() > 0.0);
    for (std::size_t f = 0; f < fluid.size(); ++f) {
      const Box& block = fluid[f];
      bool overlap = false;
      if (posed) {
        overlap = boxesOverlap(posedBounds(rest, pose0, dim), block, dim, tol);
      } else if (o.shape == ObstacleShape::Box) {
        overlap = boxesOverlap(o.box, block, dim, tol);
      } else if (o.shape == ObstacleShape::Sphere) {
        overlap = distanceToBox(o.centre, block, dim) < o.radius - tol;
      } else {
        // Cylinder: the axial intervals and the cross-section (disc against rectangle) overlap.
        const int a = o.axis;
        const bool axial = o.centre[a] - 0.5 * o.length < block.max[a] - tol &&
                           block.min[a] < o.centre[a] + 0.5 * o.length - tol;
        double s = 0.0;
        for (int d = 0; d < 3; ++d) {
          if (d == a) continue;
          const double e = std::max({block.min[d] - o.centre[d], 0.0, o.centre[d] - block.max[d]});
          s += e * e;
        }
        overlap = axial && std::sqrt(s) < o.radius - tol;
      }
      if (overlap) add(path, "overlaps the fluid block /fluid/" + std::to_string(f));
    }
  }
}

}  // namespace sluice::sim
