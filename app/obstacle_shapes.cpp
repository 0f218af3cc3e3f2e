// obstacleShapes (app/views.h), apart from views.cpp: the scene loader needs it, and this way
// the loader links without the GL renderer (the fuzz and sanitizer builds, tests/sanitize/).
#include <Eigen/Geometry>

#include "app/views.h"

namespace sluice::app {

std::vector<render::SolidShape> obstacleShapes(const sim::SimParams& params,
                                               const std::vector<Eigen::Vector3f>& colors,
                                               double t) {
  std::vector<render::SolidShape> out;
  const bool flat = params.dimension == 2;
  for (std::size_t k = 0; k < params.obstacles.size(); ++k) {
    const sim::Obstacle& o = params.obstacles[k];
    const sim::RigidPose pose = sim::poseAt(o.motion, t);
    render::SolidShape s;
    if (k < colors.size()) s.color = colors[k];
    Eigen::Matrix3d local = Eigen::Matrix3d::Identity();
    Eigen::Vector3d centre = o.centre, half = Eigen::Vector3d::Zero();
    switch (o.shape) {
      case sim::ObstacleShape::Box:
        s.kind = render::SolidShape::Kind::Box;
        centre = 0.5 * (o.box.min + o.box.max);
        half = 0.5 * (o.box.max - o.box.min);
        break;
      case sim::ObstacleShape::Sphere:
        s.kind = render::SolidShape::Kind::Sphere;
        half.setConstant(o.radius);
        break;
      case sim::ObstacleShape::Cylinder:
        s.kind = render::SolidShape::Kind::Cylinder;
        half = Eigen::Vector3d(o.radius, o.radius, 0.5 * o.length);
        local = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(),
                                                   Eigen::Vector3d::Unit(o.axis))
                    .toRotationMatrix();
        break;
    }
    if (flat) {
      centre.z() = 0.0;
      if (o.shape == sim::ObstacleShape::Box) half.z() = 0.5 * params.spacing;
    }
    s.centre = pose.apply(centre).cast<float>();
    s.rotation = (pose.rotation * local).cast<float>();
    s.halfExtents = half.cast<float>();
    out.push_back(s);
  }
  return out;
}

}  // namespace sluice::app
