#pragma once
/// @file
/// Internal to sluice::surface (includes OpenVDB): Zhu & Bridson averaged-position spheres, in
/// their own translation unit because the OpenVDB points headers (the fallback for wide supports)
/// add a minute of compile time.

#include <openvdb/openvdb.h>

#include <Eigen/Core>
#include <vector>

namespace sluice::surface::detail {

/// Narrow-band level set (half width `halfWidth` voxels, transform `xform`) of the particles at
/// `positions` as Zhu & Bridson 2005 averaged spheres of radius `radius` with kernel support
/// `support` (both m): the field of openvdb::points::rasterizeSmoothSpheres (every voxel within
/// the support of a particle gets |x - mean| - radius, the mean weighted by (1 - |x - p|^2 /
/// support^2)^3; beyond the band clamped and inactive; none in reach: background, inactive),
/// computed per leaf from the particles binned around it, in parallel, the rows vectorised, the
/// sums in float. The same active voxels and values within 2e-7 m of OpenVDB's on a lattice
/// block; bench meshes within 0.006 voxel (0.74 voxel at a few thin features of the refined dam
/// break, 20 of 1.77M triangles), volumes within 0.003 % (docs/surface.md, "Session 8").
/// Supports over 7 voxels use OpenVDB's point tools.
openvdb::FloatGrid::Ptr rasterizeAveragedSpheres(const std::vector<Eigen::Vector3f>& positions,
                                                 double radius, double support, double halfWidth,
                                                 openvdb::math::Transform::Ptr xform);

/// The same through openvdb::points::rasterizeSmoothSpheres (the reference; and the path for
/// supports over 7 voxels).
openvdb::FloatGrid::Ptr rasterizeAveragedSpheresOpenVdb(
    const std::vector<Eigen::Vector3f>& positions, double radius, double support, double halfWidth,
    openvdb::math::Transform::Ptr xform);

}  // namespace sluice::surface::detail
