// SurfaceParams::validate, apart from surface.cpp so that the scene loader (and its fuzz and
// sanitizer builds, tests/sanitize/) links without the OpenVDB translation units.
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "render/surface/surface.h"

namespace sluice::surface {
namespace {

/// OpenVDB's ParticlesToLevelSet ignores spheres under this radius in voxels (its mRmin,
/// "the Nyquist grid sampling frequency").
constexpr double kMinRadiusVoxels = 1.5;

/// Below sqrt(3)/2 spacings the spheres of a cubic lattice leave a void at every cell centre.
const double kMinRadiusRatio = std::sqrt(3.0) / 2.0;

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

std::vector<std::string> SurfaceParams::validate() const {
  std::vector<std::string> errors;
  const bool voxelOk = std::isfinite(voxelRatio) && voxelRatio > 0.0;
  const bool radiusOk = std::isfinite(radiusRatio) && radiusRatio >= kMinRadiusRatio;
  if (!voxelOk) errors.push_back("/surface/voxel_ratio: must be > 0, got " + fmt(voxelRatio));
  if (!radiusOk) {
    errors.push_back("/surface/radius_ratio: must be >= " + fmt(kMinRadiusRatio) +
                     " (sqrt(3)/2: smaller spheres leave holes inside a block of particles), got " +
                     fmt(radiusRatio));
  }
  if (voxelOk && radiusOk && radiusRatio / voxelRatio < kMinRadiusVoxels) {
    errors.push_back("/surface/voxel_ratio: voxel too coarse for the particle radius: radius is " +
                     fmt(radiusRatio / voxelRatio) + " voxels, OpenVDB drops particles under " +
                     fmt(kMinRadiusVoxels) + " voxels (need voxel_ratio <= radius_ratio / 1.5 = " +
                     fmt(radiusRatio / kMinRadiusVoxels) + "), got " + fmt(voxelRatio));
  }
  if (!(std::isfinite(adaptivity) && adaptivity >= 0.0 && adaptivity <= 1.0)) {
    errors.push_back("/surface/adaptivity: must be in [0, 1], got " + fmt(adaptivity));
  }
  if (!(std::isfinite(averagingRatio) && averagingRatio >= radiusRatio && averagingRatio <= 4.0)) {
    errors.push_back("/surface/averaging_ratio: must be in [radius_ratio, 4] = [" +
                     fmt(radiusRatio) + ", 4], got " + fmt(averagingRatio));
  }
  for (auto& e : tagging.validate())
    errors.push_back(std::move(e));
  if (smoothIterations < 0) {
    errors.push_back("/surface/smooth_iterations: must be >= 0, got " +
                     std::to_string(smoothIterations));
  }
  return errors;
}

}  // namespace sluice::surface
