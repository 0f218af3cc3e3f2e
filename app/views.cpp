#include "app/views.h"

#include <Eigen/Geometry>
#include <cctype>
#include <cstdlib>

#include "common/errors.h"

namespace sluice::app {

std::vector<float> particleValues(const sim::ParticleFrame& frame, render::ParticleField field) {
  switch (field) {
    case render::ParticleField::Speed:
      return render::speeds(frame.velocities);
    case render::ParticleField::Pressure:
      if (frame.pressures.size() != frame.size())
        throw InputError("particle view: the frame carries no pressures");
      return frame.pressures;
    case render::ParticleField::Density:
      if (frame.densities.size() != frame.size())
        throw InputError("particle view: the frame carries no densities");
      return frame.densities;
    case render::ParticleField::Vorticity:
      return render::vorticity(frame.positions, frame.velocities, frame.densities,
                               frame.particleMass, frame.restDensity, frame.smoothingLength,
                               frame.dimension);
  }
  return {};
}

render::Image renderParticleView(render::Renderer& renderer, const sim::ParticleFrame& frame,
                                 const ParticleViewSettings& settings, const render::View& view) {
  const std::vector<float> values = particleValues(frame, settings.field);
  const auto [lo, hi] = settings.range ? *settings.range : render::finiteRange(values);
  render::ParticleStyle style;
  style.radius = static_cast<float>(settings.radiusRatio * frame.spacing);
  style.spheres = frame.dimension == 3;
  style.colorMap = static_cast<int>(settings.colorMap);
  style.rangeMin = lo;
  style.rangeMax = hi;
  style.legend = settings.legend;
  style.label = render::particleFieldLabel(settings.field);
  return renderer.renderParticles(frame.positions, values, style, view);
}

FrameRange parseFrameRange(const std::string& text) {
  const auto bad = [&]() -> InputError {
    return InputError("--frames: expected A:B, A:, :B or N with frame numbers 0 <= A <= B, got '" +
                      text + "'");
  };
  const auto number = [&](const std::string& s) {
    if (s.empty() || s.size() > 9) throw bad();
    for (char c : s)
      if (!std::isdigit(static_cast<unsigned char>(c))) throw bad();
    return std::atoi(s.c_str());
  };
  FrameRange r;
  const auto colon = text.find(':');
  if (colon == std::string::npos) {
    r.first = r.last = number(text);
    return r;
  }
  const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
  if (a.empty() && b.empty()) throw bad();
  r.first = a.empty() ? 0 : number(a);
  r.last = b.empty() ? -1 : number(b);
  if (r.last >= 0 && r.last < r.first) throw bad();
  return r;
}

}  // namespace sluice::app
