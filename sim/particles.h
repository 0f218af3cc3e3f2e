#pragma once
/// @file
/// ParticleSet: the one owner of the persistent particle state, stored as structure of arrays
/// (one std::vector per attribute, after SPlisHSPlasH's FluidModel).
///
/// Boundary and fluid particles live in one set, split by index: [0, boundaryCount) are the
/// fixed boundary particles, [boundaryCount, size()) the fluid. Any reordering goes through
/// permuteFluid(), which touches every array, so no attribute can fall out of step.
/// Scratch values of one time step (accelerations, half-step state) are not attributes: the
/// solver recomputes them after each reordering.

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <Eigen/Core>

#include <cstdint>
#include <vector>

namespace sluice::sim {

template <int Dim>
struct ParticleSet {
  using VecD = Eigen::Matrix<double, Dim, 1>;
  using VecF = Eigen::Matrix<float, Dim, 1>;

  std::vector<VecD> position;     ///< m; double so that small per-step displacements are not lost
  std::vector<VecF> velocity;     ///< m/s; zero for boundary particles
  std::vector<float> density;     ///< kg/m^3
  std::vector<float> mass;        ///< kg (2D: kg/m)
  std::vector<std::uint32_t> id;  ///< creation index; fluid ids are 0..initialFluid-1
  std::size_t boundaryCount = 0;
  // History of the multi-step integrators, empty (and free) unless the integrator needs it;
  // indexed like the attributes above, so they follow every permutation.
  std::vector<VecF> previousVelocity;      ///< Verlet: v^{n-1}
  std::vector<float> previousDensity;      ///< Verlet: rho^{n-1}
  std::vector<VecF> previousAcceleration;  ///< Beeman: a^{n-1}
  std::vector<float> previousDensityRate;  ///< Beeman: drho/dt^{n-1}

  std::size_t size() const { return position.size(); }
  std::size_t fluidCount() const { return position.size() - boundaryCount; }

  void add(const VecD& x, const VecF& v, float rho, float m, std::uint32_t identifier) {
    position.push_back(x);
    velocity.push_back(v);
    density.push_back(rho);
    mass.push_back(m);
    id.push_back(identifier);
  }

  /// Reorders the fluid range: new fluid particle k is old fluid particle order[k] (indices
  /// relative to boundaryCount). Fluid particles not named in `order` are dropped, so the fluid
  /// count becomes order.size(). Every attribute array is permuted here and only here.
  void permuteFluid(const std::vector<std::uint32_t>& order) {
    permute(position, order, mScratchPosition);
    permute(velocity, order, mScratchVelocity);
    permute(density, order, mScratchFloat);
    permute(mass, order, mScratchFloat);
    permute(id, order, mScratchId);
    if (!previousVelocity.empty()) permute(previousVelocity, order, mScratchVelocity);
    if (!previousDensity.empty()) permute(previousDensity, order, mScratchFloat);
    if (!previousAcceleration.empty()) permute(previousAcceleration, order, mScratchVelocity);
    if (!previousDensityRate.empty()) permute(previousDensityRate, order, mScratchFloat);
  }

  /// Bytes held by the attribute arrays and their scratch copies.
  std::size_t memoryBytes() const {
    return position.capacity() * sizeof(VecD) + velocity.capacity() * sizeof(VecF) +
           (density.capacity() + mass.capacity()) * sizeof(float) +
           id.capacity() * sizeof(std::uint32_t) + mScratchPosition.capacity() * sizeof(VecD) +
           mScratchVelocity.capacity() * sizeof(VecF) + mScratchFloat.capacity() * sizeof(float) +
           mScratchId.capacity() * sizeof(std::uint32_t) +
           (previousVelocity.capacity() + previousAcceleration.capacity()) * sizeof(VecF) +
           (previousDensity.capacity() + previousDensityRate.capacity()) * sizeof(float);
  }

 private:
  template <class T>
  void permute(std::vector<T>& values, const std::vector<std::uint32_t>& order,
               std::vector<T>& scratch) {
    // Parallel gather and copy back: with one thread per core this was the largest serial
    // part of the neighbour stage.
    const std::size_t base = boundaryCount;
    scratch.resize(order.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, order.size(), 4096), [&](const auto& r) {
      for (std::size_t k = r.begin(); k < r.end(); ++k)
        scratch[k] = values[base + order[k]];
    });
    values.resize(base + order.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, order.size(), 4096), [&](const auto& r) {
      std::copy(scratch.begin() + static_cast<std::ptrdiff_t>(r.begin()),
                scratch.begin() + static_cast<std::ptrdiff_t>(r.end()),
                values.begin() + static_cast<std::ptrdiff_t>(base + r.begin()));
    });
  }

  // Reused between reorderings so that a step allocates nothing.
  std::vector<VecD> mScratchPosition;
  std::vector<VecF> mScratchVelocity;
  std::vector<float> mScratchFloat;
  std::vector<std::uint32_t> mScratchId;
};

}  // namespace sluice::sim
