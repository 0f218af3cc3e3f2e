#pragma once
/// @file
/// Surface tagging: which particles lie at the free surface. No OpenVDB here, so this file and
/// tagging.cpp compile in seconds; reconstructSurface uses the tags to rasterise only the surface
/// shell and fill the interior cheaply.

#include <cstdint>
#include <string>
#include <vector>

#include "sim/frame.h"

namespace sluice::surface {

struct TaggingParams {
  /// Kernel support radius over particle spacing (dimensionless): neighbours within this
  /// distance count towards a particle's density.
  double supportRatio = 2.5;
  /// A particle is tagged when its kernel density falls short of the interior value by more than
  /// this fraction (dimensionless, 0 < threshold < 1).
  double threshold = 0.15;

  /// Every problem found, as "<json path>: <what is wrong>". Empty when valid.
  std::vector<std::string> validate() const;
};

/// Kernel density of every particle relative to the interior of a full lattice (1 inside a
/// block of particles on the lattice of spacing frame.spacing, ~0.5 at a flat face), with the
/// poly6 kernel (1 - q^2)^3 of support `supportRatio * spacing`, summed over the particle's
/// neighbours and itself. 2D frames use the 2D kernel in the z = 0 plane. Deterministic (each value
/// is a sum in a fixed order). Throws InputError for invalid params or a frame without a spacing.
std::vector<float> relativeDensity(const sim::ParticleFrame& frame, const TaggingParams& params);

/// 1 for surface particles (relative density < 1 - threshold), 0 for interior ones.
std::vector<std::uint8_t> tagSurface(const sim::ParticleFrame& frame, const TaggingParams& params);

/// The tagging stage: fills `frame.surfaceTags` with tagSurface(frame, params), one per particle.
/// The app runs it for every frame it reconstructs or exports; reconstructSurface and the
/// particle exports then read the tags from the frame.
void tagFrame(sim::ParticleFrame& frame, const TaggingParams& params);

/// Same, from densities relativeDensity() already computed.
std::vector<std::uint8_t> tagSurface(const std::vector<float>& relative, double threshold);

/// `tags` with every particle within `radius` (m) of a tagged one tagged too. Throws Error when
/// the sizes differ.
std::vector<std::uint8_t> expandTags(const sim::ParticleFrame& frame,
                                     const std::vector<std::uint8_t>& tags, double radius);

/// 1 for every particle with no other particle closer than `radius` (m), 0 for the others: the
/// isolated drops of a spray, which reconstructSurface gives their own sphere instead of sending
/// them through the smoothing. Only particles with `candidates[i]` != 0 are examined (the others
/// are 0; reconstructSurface passes the surface tags: an interior particle has neighbours). The
/// search stops at the first neighbour found, so a candidate in a crowd costs a few distance
/// tests. Throws Error when the sizes differ.
std::vector<std::uint8_t> isolatedParticles(const sim::ParticleFrame& frame, double radius,
                                            const std::vector<std::uint8_t>& candidates);

/// Relative density of a full cubic (3D) or square (2D) lattice: the normalisation of
/// relativeDensity, the sum of the kernel over the lattice points within the support.
double latticeDensity(int dimension, double supportRatio);

}  // namespace sluice::surface
