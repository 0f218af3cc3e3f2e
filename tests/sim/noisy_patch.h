#pragma once

// The density-noise patch shared by the density-treatment tests (diffusion and filters) and the
// viscosity tests (laminar and SPS): a 2D square of still water with no gravity and no wall within
// reach, given a random velocity field so that the continuity equation builds particle-scale
// density noise.

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "sim/simulation.h"

namespace sluice::test {

/// The patch's parameters: 0.4 m square of dp = 0.01 m in a 1 m box, c0 = 10 m/s, no gravity.
/// Callers set the density treatment under test before `noisyPatch`.
inline sim::SimParams noisyPatchParams() {
  sim::SimParams p;
  p.dimension = 2;
  p.gravity = Eigen::Vector3d::Zero();
  p.soundSpeed = 10.0;
  p.spacing = 0.01;
  p.container = sim::Box{{0, 0, 0}, {1, 1, 0}};
  p.fluid.push_back({sim::Box{{0.3, 0.3, 0}, {0.7, 0.7, 0}}, Eigen::Vector3d::Zero()});
  return p;
}

/// The simulation of `p` with the same random velocities (uniform in +-0.3 m/s, seed 3) on
/// every call, so two runs differ only by the option under test.
inline std::unique_ptr<sim::Simulation> noisyPatch(const sim::SimParams& p) {
  auto s = sim::Simulation::create(p);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  for (std::size_t i = 0; i < s->stats().fluidParticles; ++i)
    s->setFluidVelocity(i, Eigen::Vector3d(u(rng), u(rng), 0.0));
  return s;
}

/// Standard deviation of the density over the patch's interior: particles more than 4 h from
/// the free edges, whose kernel deficit is not noise.
inline double interiorDensityStd(const sim::ParticleFrame& f, double spacing) {
  double sum = 0, sum2 = 0;
  int n = 0;
  const double m = 4 * 1.3 * spacing;
  for (std::size_t i = 0; i < f.positions.size(); ++i) {
    const Eigen::Vector3f x = f.positions[i];
    if (x.x() < 0.3 + m || x.x() > 0.7 - m || x.y() < 0.3 + m || x.y() > 0.7 - m) continue;
    sum += f.densities[i];
    sum2 += static_cast<double>(f.densities[i]) * f.densities[i];
    ++n;
  }
  const double mean = sum / n;
  return std::sqrt(std::max(0.0, sum2 / n - mean * mean));
}

}  // namespace sluice::test
