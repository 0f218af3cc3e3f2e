// Linear momentum conservation of the pair forces (Price 2012, J. Comput. Phys. 231:759): a blob
// of fluid with random velocities, no gravity and no wall within reach, must keep its total
// momentum to float rounding. Every pair force is evaluated from both sides, so this also checks
// that the neighbour lists are symmetric: a pair missing from one side breaks it at once.
#include <gtest/gtest.h>

#include <random>

#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::KernelType;
using sluice::sim::SimParams;
using sluice::sim::Simulation;

Eigen::Vector3d momentum(const sluice::sim::ParticleFrame& f, double* scale) {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  *scale = 0.0;
  for (const auto& v : f.velocities) {
    p += f.particleMass * v.cast<double>();
    *scale += f.particleMass * v.cast<double>().norm();
  }
  return p;
}

void checkConserved(int dim, KernelType kernel,
                    sluice::sim::Integrator integrator = sluice::sim::Integrator::Symplectic) {
  SimParams p;
  p.dimension = dim;
  p.gravity = Eigen::Vector3d::Zero();
  p.soundSpeed = 10.0;
  p.kernel = kernel;
  p.integrator = integrator;
  p.spacing = dim == 2 ? 0.01 : 0.02;
  p.alpha = 0.1;  // viscosity on, so its pair term is checked too
  p.container = Box{{0, 0, 0}, {1, 1, dim == 3 ? 1.0 : 0.0}};
  const double lo = 0.4, hi = dim == 2 ? 0.6 : 0.64;
  p.fluid.push_back(
      {Box{{lo, lo, dim == 3 ? lo : 0.0}, {hi, hi, dim == 3 ? hi : 0.0}}, Eigen::Vector3d::Zero()});
  const auto sim = Simulation::create(p);
  const std::size_t n = sim->stats().fluidParticles;
  ASSERT_GT(n, 300u);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (std::size_t i = 0; i < n; ++i) {
    sim->setFluidVelocity(i, Eigen::Vector3d(u(rng), u(rng), dim == 3 ? u(rng) : 0.0));
  }
  double scale0 = 0.0;
  const Eigen::Vector3d p0 = momentum(sim->frame(), &scale0);
  for (int i = 0; i < 40; ++i)
    sim->step();
  double scale = 0.0;
  const Eigen::Vector3d p1 = momentum(sim->frame(), &scale);
  // The random field is strongly sheared: the forces really act.
  EXPECT_LT(scale, 0.999 * scale0) << "viscosity should dissipate some of the motion";
  // Float pair arithmetic, summed in double here: 1e-5 of the momentum scale is far below what
  // one missing pair would cause (about 1/n of a particle's momentum change per step).
  EXPECT_LT((p1 - p0).norm(), 1e-5 * scale0) << "dim " << dim << ": " << (p1 - p0).transpose();
  EXPECT_EQ(sim->stats().removedParticles, 0u);
}

TEST(Momentum, ConservedByPairForces2D) {
  checkConserved(2, KernelType::CubicSpline);
  checkConserved(2, KernelType::Wendland);
  checkConserved(2, KernelType::Gaussian);
  checkConserved(2, KernelType::Quadratic);
}

// Every integrator applies the same pair forces to both sides of a pair: all conserve.
TEST(Momentum, ConservedByEveryIntegrator) {
  using sluice::sim::Integrator;
  for (Integrator i : {Integrator::PredictorCorrector, Integrator::Verlet, Integrator::Beeman}) {
    checkConserved(2, KernelType::CubicSpline, i);
  }
  checkConserved(3, KernelType::Wendland, Integrator::Verlet);
}

TEST(Momentum, ConservedByPairForces3D) {
  checkConserved(3, KernelType::CubicSpline);
  checkConserved(3, KernelType::Wendland);
  checkConserved(3, KernelType::Gaussian);
  checkConserved(3, KernelType::Quadratic);
}

}  // namespace
