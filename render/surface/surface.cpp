#include "render/surface/surface.h"

#include "common/errors.h"

namespace sluice::surface {
std::vector<std::string> SurfaceParams::validate() const { return {}; }  // placeholder
render::Mesh reconstructSurface(const sim::ParticleFrame&, const SurfaceParams&, SurfaceStats*) {
  throw Error("surface reconstruction: not built yet");  // placeholder, surface owner
}
}  // namespace sluice::surface
