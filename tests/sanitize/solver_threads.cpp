// The solver's parallel stage loop under the sanitizers (tests/sanitize/): a small dam break run
// on 2 threads must take the same steps, bit for bit, as on 1 thread (the state may not depend
// on the thread count, docs/solver.md), with no data race (TSan), out-of-bounds access or
// undefined behaviour (ASan + UBSan) on the way. Every stage runs: neighbour search with its
// parallel counting sort, density and force pair loops, MLS filter, kernel correction, SPS
// eddy viscosity, delta-SPH diffusion, wall forces. One kernel per dimension is instantiated
// directly (WcsphSolver<Dim, Kernel>), not through Simulation::create: under a sanitizer each
// instantiation costs about a minute of compilation, and the pair loops are the same template
// code for every kernel. The address tree, which builds every solver anyway, goes through
// Simulation::create to the same instantiations.
#include <gtest/gtest.h>

#include <cstring>
#include <memory>

#include "sim/kernels.h"
#include "sim/simulation.h"
#include "sim/wcsph_solver.h"

namespace {

using sluice::sim::Box;
using sluice::sim::FluidBlock;
using sluice::sim::SimParams;
using sluice::sim::Simulation;

SimParams damBreak(int dim, bool extras) {
  SimParams p;
  p.dimension = dim;
  p.gravity = Eigen::Vector3d(0, -9.81, 0);
  p.spacing = dim == 3 ? 0.02 : 0.01;
  p.container = Box{{0, 0, 0}, {0.4, 0.3, dim == 3 ? 0.1 : 0.0}};
  FluidBlock block;
  block.box = Box{{0, 0, 0}, {0.1, 0.2, dim == 3 ? 0.1 : 0.0}};
  p.fluid.push_back(block);
  p.endTime = 1.0;
  p.boundaryForces = true;
  if (extras) {
    p.densityFilter = sluice::sim::DensityFilter::Mls;
    p.densityFilterEvery = 5;
    p.kernelCorrection = true;
    p.viscosity = sluice::sim::ViscosityType::LaminarSps;
  } else {
    p.densityDiffusion = 0.1;
  }
  return p;
}

template <int Dim, class Kernel>
std::unique_ptr<Simulation> make(SimParams p, int threads) {
  p.kernel = Dim == 2 ? sluice::sim::KernelType::Wendland : sluice::sim::KernelType::CubicSpline;
  p.threads = threads;
  const auto errors = p.validate();
  EXPECT_TRUE(errors.empty()) << (errors.empty() ? "" : errors.front());
#ifdef SLUICE_SOLVER_THREADS_VIA_CREATE
  // The address tree links every solver (sluice_full): the same instantiation, compiled once.
  return Simulation::create(p);
#else
  return std::make_unique<sluice::sim::WcsphSolver<Dim, Kernel>>(p);
#endif
}

template <int Dim, class Kernel>
void checkThreadsAgree(bool extras, int steps) {
  const SimParams p = damBreak(Dim, extras);
  const auto one = make<Dim, Kernel>(p, 1);
  const auto two = make<Dim, Kernel>(p, 2);
  for (int s = 0; s < steps; ++s) {
    one->step();
    two->step();
  }
  const auto a = one->frame(), b = two->frame();
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 100u);
  EXPECT_EQ(one->stats().time, two->stats().time);
  EXPECT_GT(one->stats().time, 0.0);
  // Bit-identical: the same pair sums in the same order on any thread count.
  EXPECT_EQ(std::memcmp(a.positions.data(), b.positions.data(),
                        a.positions.size() * sizeof(a.positions[0])),
            0);
  EXPECT_EQ(std::memcmp(a.densities.data(), b.densities.data(),
                        a.densities.size() * sizeof(a.densities[0])),
            0);
  // The column really moves (the cell sort reorders particles between steps).
  float maxSpeed = 0.0f;
  for (const auto& v : a.velocities)
    maxSpeed = std::max(maxSpeed, v.norm());
  EXPECT_GT(maxSpeed, 0.01f);
  const Box all{{-1, -1, -1}, {1, 1, 1}};
  EXPECT_EQ(one->boundaryForce(all).force, two->boundaryForce(all).force);
}

TEST(SolverThreads, TwoThreadsMatchOne2D) {
  checkThreadsAgree<2, sluice::sim::WendlandC2Kernel<2>>(false, 200);
}

TEST(SolverThreads, TwoThreadsMatchOne2DWithFilterCorrectionAndSps) {
  checkThreadsAgree<2, sluice::sim::WendlandC2Kernel<2>>(true, 100);
}

TEST(SolverThreads, TwoThreadsMatchOne3D) {
  checkThreadsAgree<3, sluice::sim::CubicSplineKernel<3>>(false, 20);
}

}  // namespace
