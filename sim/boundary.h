#pragma once
/// @file
/// Solid bodies inside the tank: obstacles (boxes, spheres, cylinders) made of boundary
/// particles, their prescribed motion (piston and flap wave makers), and the boundary treatment
/// (dynamic or repulsive boundary particles). Plain value types plus pure functions, so the
/// scene loader, the solvers and the renderer's pose of a body all agree.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "sim/frame.h"

namespace sluice::sim {

/// How boundary particles act on the fluid; scene key /solver/boundary_type.
enum class BoundaryType {
  /// Dynamic boundary particles (Crespo et al. 2007): density from the continuity equation,
  /// pressure from the EOS, in the same pair loop as the fluid.
  Dynamic,
  /// Repulsive boundary particles (Monaghan 1994): a Lennard-Jones-like central force on fluid
  /// particles closer than the initial spacing; no pressure, density or viscosity exchange.
  Repulsive,
};

enum class ObstacleShape { Box, Sphere, Cylinder };

/// Prescribed rigid motion of an obstacle; scene key /obstacles/*/motion.
enum class MotionType { None, Piston, Flap };

struct Motion {
  MotionType type = MotionType::None;
  /// Piston: unit direction of the translation. Flap: unit rotation axis (2D: always +z).
  Eigen::Vector3d axis{1.0, 0.0, 0.0};
  Eigen::Vector3d hinge = Eigen::Vector3d::Zero();  ///< m, flap: a point on the rotation axis
  double amplitude = 0.0;  ///< piston: m; flap: rad (right-handed about axis)
  double period = 1.0;     ///< s, > 0
  double phase = 0.0;      ///< rad: s(t) = amplitude ramp(t) sin(2 pi t / period + phase)
  /// s: the amplitude grows as (1 - cos(pi t / ramp)) / 2 over [0, ramp], so that the body
  /// starts without a jump in velocity; 0: no ramp.
  double ramp = 0.0;
  /// Piston time series (m, at `times` s, strictly increasing), linearly interpolated and held
  /// constant outside; when given it replaces the sinusoid.
  std::vector<double> times;
  std::vector<double> displacements;

  /// The stroke coordinate (piston: m, flap: rad) at time t and its rate of change.
  void at(double t, double& value, double& rate) const;
  /// Smallest and largest stroke over all times (the reach checked against the container).
  void range(double& lo, double& hi) const;
};

/// A solid obstacle of boundary particles, at rest pose t = 0 before its motion is applied.
struct Obstacle {
  ObstacleShape shape = ObstacleShape::Box;
  Box box;                                           ///< m, box
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  ///< m, sphere and cylinder
  double radius = 0.0;                               ///< m, sphere and cylinder
  double length = 0.0;                               ///< m, cylinder (3D), along `axis`
  int axis = 2;                                      ///< cylinder: 0 x, 1 y, 2 z
  Motion motion;

  /// Signed distance to the surface in the body frame (negative inside), m. In 2D a sphere is a
  /// disc and z is ignored.
  double signedDistance(const Eigen::Vector3d& x, int dimension) const;
  /// Axis-aligned bounds in the body frame.
  Box bounds(int dimension) const;
};

/// The rigid transform of a body at one time: x = pivot + rotation (x0 - pivot) + translation,
/// v = velocity + omega x (x - pivot - translation).
struct RigidPose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();  ///< m
  Eigen::Vector3d pivot = Eigen::Vector3d::Zero();        ///< m
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();     ///< m/s
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();        ///< rad/s

  Eigen::Vector3d apply(const Eigen::Vector3d& x0) const {
    return pivot + rotation * (x0 - pivot) + translation;
  }
  /// Velocity of the body point now at x.
  Eigen::Vector3d velocityAt(const Eigen::Vector3d& x) const {
    return velocity + omega.cross(x - pivot - translation);
  }
};

/// The pose of a body with this motion at time t (identity for MotionType::None).
RigidPose poseAt(const Motion& motion, double t);

/// Boundary particles of the obstacles, at rest pose: lattice points of the container's lattice
/// (container.min + (i + 1/2) spacing per axis) inside each shape and within `layers` spacings
/// of its surface, so a large body is a shell and the first layer sits half a spacing inside the
/// surface, like the walls. Points of overlapping static obstacles are kept once.
struct ObstacleParticles {
  std::vector<Eigen::Vector3d> positions;  ///< m (2D: z = 0)
  std::vector<int> body;                   ///< index into the obstacle list, per particle
};
ObstacleParticles obstacleParticles(const std::vector<Obstacle>& obstacles, const Box& container,
                                    double spacing, int layers, int dimension);

/// Checks of the obstacle list, appended as "<json path>: <what>" (SimParams::validate()):
/// shape parameters, inside the container over the whole motion, no overlap with a fluid block
/// at t = 0, motion parameters.
void validateObstacles(const std::vector<Obstacle>& obstacles, const Box& container,
                       const std::vector<Box>& fluid, double spacing, int dimension,
                       std::vector<std::string>& errors);

}  // namespace sluice::sim
