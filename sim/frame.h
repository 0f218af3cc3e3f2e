#pragma once
/// @file
/// ParticleFrame: the read-only snapshot of the fluid that the simulation hands to later stages
/// (surface reconstruction, rendering, probes). It is a plain value type: tests build one by
/// hand without running a simulation.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace sluice::sim {

/// Axis-aligned box [min, max] in metres. In 2D the z components are ignored (and kept 0).
struct Box {
  Eigen::Vector3d min = Eigen::Vector3d::Zero();  ///< m
  Eigen::Vector3d max = Eigen::Vector3d::Zero();  ///< m
};

/// Fluid particles of one output frame. Positions are always 3D; 2D frames have z = 0.
/// Coordinates: y is up (gravity is normally (0, -g, 0)).
struct ParticleFrame {
  int dimension = 3;             ///< 2 or 3
  double time = 0.0;             ///< s, simulated time of the snapshot
  double spacing = 0.0;          ///< m, initial particle spacing dp
  double smoothingLength = 0.0;  ///< m, kernel smoothing length h (support radius 2h)
  double restDensity = 0.0;      ///< kg/m^3
  double particleMass = 0.0;     ///< kg (per unit depth in 2D: kg/m)
  Box container;                 ///< m, the tank interior (for drawing walls and floor)

  std::vector<Eigen::Vector3f> positions;   ///< m
  std::vector<Eigen::Vector3f> velocities;  ///< m/s
  std::vector<float> densities;             ///< kg/m^3
  std::vector<float> pressures;             ///< Pa
  /// Free-surface tag per particle, in frame order: 1 at the free surface, 0 inside. Filled by
  /// the tagging stage (surface::tagFrame, kernel density deficit, docs/surface.md); empty when
  /// no tagging ran (a frame is tagged only when it is reconstructed or exported). The surface
  /// reconstruction rasterises the tagged particles and fills the interior from the others.
  std::vector<std::uint8_t> surfaceTags;

  std::size_t size() const { return positions.size(); }
};

}  // namespace sluice::sim
