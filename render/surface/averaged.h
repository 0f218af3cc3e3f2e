#pragma once
/// @file
/// Internal to sluice::surface (includes OpenVDB): Zhu & Bridson averaged-position spheres, in
/// their own translation unit because the OpenVDB points headers add a minute of compile time.

#include <openvdb/openvdb.h>

#include <Eigen/Core>
#include <vector>

namespace sluice::surface::detail {

/// Narrow-band level set (half width `halfWidth` voxels, transform `xform`) of the particles at
/// `positions` as Zhu & Bridson 2005 averaged spheres of radius `radius` with kernel support
/// `support` (both m): openvdb::points::rasterizeSmoothSpheres.
openvdb::FloatGrid::Ptr rasterizeAveragedSpheres(const std::vector<Eigen::Vector3f>& positions,
                                                 double radius, double support, double halfWidth,
                                                 openvdb::math::Transform::Ptr xform);

}  // namespace sluice::surface::detail
