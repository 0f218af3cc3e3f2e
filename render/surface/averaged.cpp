// Zhu & Bridson 2005 averaged spheres through OpenVDB's point tools (see averaged.h).

#include "render/surface/averaged.h"

#include <openvdb/points/PointConversion.h>
#include <openvdb/points/PointRasterizeSDF.h>

namespace sluice::surface::detail {

openvdb::FloatGrid::Ptr rasterizeAveragedSpheres(const std::vector<Eigen::Vector3f>& positions,
                                                 double radius, double support, double halfWidth,
                                                 openvdb::math::Transform::Ptr xform) {
  std::vector<openvdb::Vec3f> points(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i)
    points[i] = openvdb::Vec3f(positions[i].x(), positions[i].y(), positions[i].z());
  // The point grid only partitions the points for the neighbour search: voxels one support wide
  // hold a few dozen points each.
  const auto pointXform = openvdb::math::Transform::createLinearTransform(support);
  const auto pointGrid =
      openvdb::points::createPointDataGrid<openvdb::points::NullCodec,
                                           openvdb::points::PointDataGrid>(points, *pointXform);
  return openvdb::points::rasterizeSmoothSpheres<openvdb::points::PointDataGrid>(
      *pointGrid, radius, support, halfWidth, xform);
}

}  // namespace sluice::surface::detail
