#pragma once
/// @file
/// What a run renders per frame besides the plain stages: the particle view's settings, the
/// frame range of `sluice run --frames`, and the per-frame camera.

#include <optional>
#include <string>
#include <utility>

#include "render/common/colormap.h"
#include "render/common/particle_fields.h"
#include "render/gl/renderer.h"
#include "sim/frame.h"
#include "sim/params.h"

namespace sluice::app {

/// /particles in the scene: the colour-mapped particle view written to DIR/frames_particles/.
struct ParticleViewSettings {
  render::ParticleField field = render::ParticleField::Speed;
  render::ColorMap colorMap = render::ColorMap::Viridis;
  /// Fixed colour range; absent: each frame's own finite minimum and maximum.
  std::optional<std::pair<float, float>> range;
  double radiusRatio = 0.5;  ///< sphere / disc radius over the particle spacing
  bool legend = true;
};

/// The field's value per particle of `frame` (pressure and density need the frame's arrays:
/// InputError if they are missing).
std::vector<float> particleValues(const sim::ParticleFrame& frame, render::ParticleField field);

/// Renders the particle view of one frame: spheres in 3D, discs in 2D.
render::Image renderParticleView(render::Renderer& renderer, const sim::ParticleFrame& frame,
                                 const ParticleViewSettings& settings, const render::View& view);

/// The scene's obstacles as the renderer draws them, each at its pose at time t (moving bodies
/// follow their prescribed motion), with its colour. 2D shapes get a thickness of one spacing
/// in z, so that the flat-region view (a mesh frame) shows them too.
std::vector<render::SolidShape> obstacleShapes(const sim::SimParams& params,
                                               const std::vector<Eigen::Vector3f>& colors,
                                               double t);

/// Inclusive range of global frame indices, from `--frames A:B`.
struct FrameRange {
  int first = 0;
  int last = -1;  ///< -1: up to the scene's last frame
};

/// Parses "A:B", "A:" (to the end), ":B" (from 0) or "N" (one frame); A <= B, non-negative.
/// Throws InputError naming the text.
FrameRange parseFrameRange(const std::string& text);

}  // namespace sluice::app
