// Linear momentum conservation of the pair forces (Price 2012, J. Comput. Phys. 231:759): a blob
// of fluid with random velocities, no gravity and no wall within reach, must keep its total
// momentum to float rounding. Every pair force is evaluated from both sides, so this also checks
// that the neighbour lists are symmetric: a pair missing from one side breaks it at once.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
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

// Price (2012) per viscosity model on a random patch, in 2D and 3D: linear and angular momentum
// about the patch centre. Every pair term here is antisymmetric in (a, b), so linear momentum is
// kept to rounding by all. Angular momentum needs central pair forces (along r_ab): pressure and
// artificial viscosity are; the laminar force of Lo & Shao acts along v_ab and the SPS stress
// along tau r_ab, so those two change it by a discretisation error that the test measures and
// bounds separately (see docs/validation.md).
namespace {

struct Budget {
  double linear = 0, angular = 0, linearScale = 0, angularScale = 0, dissipated = 0;
};

Budget momentumBudget(
    int dim, sluice::sim::ViscosityType visc, bool correction = false,
    sluice::sim::DensityDiffusion diffusion = sluice::sim::DensityDiffusion::MolteniColagrossi,
    double delta = 0.0, sluice::sim::LaminarForm form = sluice::sim::LaminarForm::LoShao,
    sluice::sim::ParticleShifting shifting = sluice::sim::ParticleShifting::None) {
  SimParams p;
  p.dimension = dim;
  p.gravity = Eigen::Vector3d::Zero();
  p.soundSpeed = 10.0;
  p.kernel = KernelType::Wendland;
  p.spacing = dim == 2 ? 0.01 : 0.02;
  p.viscosity = visc;
  p.alpha = 0.1;
  p.laminarViscosity = 2e-3;
  p.spsSmagorinsky = 0.3;
  p.kernelCorrection = correction;
  p.densityDiffusion = delta;
  p.densityDiffusionForm = diffusion;
  p.laminarForm = form;
  p.shifting = shifting;
  p.container = Box{{0, 0, 0}, {1, 1, dim == 3 ? 1.0 : 0.0}};
  const double lo = 0.4, hi = dim == 2 ? 0.6 : 0.64;
  p.fluid.push_back(
      {Box{{lo, lo, dim == 3 ? lo : 0.0}, {hi, hi, dim == 3 ? hi : 0.0}}, Eigen::Vector3d::Zero()});
  const auto sim = Simulation::create(p);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (std::size_t i = 0; i < sim->stats().fluidParticles; ++i)
    sim->setFluidVelocity(i, Eigen::Vector3d(u(rng), u(rng), dim == 3 ? u(rng) : 0.0));
  const Eigen::Vector3d centre(0.5, 0.5, dim == 3 ? 0.52 : 0.0);
  auto measure = [&](Eigen::Vector3d& lin, Eigen::Vector3d& ang, double& ls, double& as) {
    const auto f = sim->frame();
    lin.setZero();
    ang.setZero();
    ls = as = 0;
    for (std::size_t i = 0; i < f.positions.size(); ++i) {
      const Eigen::Vector3d x = f.positions[i].cast<double>() - centre;
      const Eigen::Vector3d v = f.velocities[i].cast<double>();
      lin += f.particleMass * v;
      ang += f.particleMass * x.cross(v);
      ls += f.particleMass * v.norm();
      as += f.particleMass * x.norm() * v.norm();
    }
  };
  Eigen::Vector3d l0, a0, l1, a1;
  double ls0, as0, ls1, as1;
  measure(l0, a0, ls0, as0);
  for (int i = 0; i < 40; ++i)
    sim->step();
  measure(l1, a1, ls1, as1);
  EXPECT_EQ(sim->stats().removedParticles, 0u);
  Budget b;
  b.linear = (l1 - l0).norm();
  b.angular = (a1 - a0).norm();
  b.linearScale = ls0;
  b.angularScale = as0;
  b.dissipated = 1.0 - ls1 / ls0;
  std::printf("%dD visc %d form %d kgc %d shifting %d: |dP|/P %.2e, |dL|/L %.2e, dissipated %.3f\n",
              dim, static_cast<int>(visc), static_cast<int>(form), correction,
              static_cast<int>(shifting), b.linear / ls0, b.angular / as0, b.dissipated);
  return b;
}

}  // namespace

TEST(Momentum, EveryViscosityKeepsLinearMomentum) {
  using sluice::sim::ViscosityType;
  for (int dim : {2, 3}) {
    for (ViscosityType v : {ViscosityType::None, ViscosityType::Artificial, ViscosityType::Laminar,
                            ViscosityType::LaminarSps}) {
      const Budget b = momentumBudget(dim, v);
      if (v != ViscosityType::None) {
        EXPECT_GT(b.dissipated, 0.001) << "the viscosity must act";
      }
      // Float pair arithmetic summed in double: 1e-5 of the scale is rounding.
      EXPECT_LT(b.linear, 1e-5 * b.linearScale) << dim << "D, type " << static_cast<int>(v);
    }
  }
}

TEST(Momentum, CentralForcesKeepAngularMomentum) {
  using sluice::sim::ViscosityType;
  for (int dim : {2, 3}) {
    for (ViscosityType v : {ViscosityType::None, ViscosityType::Artificial}) {
      const Budget b = momentumBudget(dim, v);
      EXPECT_LT(b.angular, 1e-5 * b.angularScale) << dim << "D, type " << static_cast<int>(v);
    }
  }
}

TEST(Momentum, MonaghanLaminarFormKeepsAngularMomentum) {
  // Monaghan's (2005) laminar term is a central pair force (along r_ab): both momenta to
  // rounding, like the artificial viscosity, while it dissipates as much as the other forms.
  using sluice::sim::ViscosityType;
  for (int dim : {2, 3}) {
    const Budget b = momentumBudget(dim, ViscosityType::Laminar, false,
                                    sluice::sim::DensityDiffusion::MolteniColagrossi, 0.0,
                                    sluice::sim::LaminarForm::Monaghan);
    EXPECT_GT(b.dissipated, 0.05) << "the viscosity must act";
    EXPECT_LT(b.linear, 1e-5 * b.linearScale) << dim << "D";
    EXPECT_LT(b.angular, 1e-5 * b.angularScale) << dim << "D";
  }
}

TEST(Momentum, NonCentralViscosityAngularMomentumError) {
  // Lo & Shao and Morris act along v_ab, SPS along tau r_ab, the kernel correction bends grad W
  // off r_ab: linear momentum stays exact (antisymmetric pair terms) but angular momentum
  // changes by a discretisation error of the model, not rounding. It is bounded well below the
  // momentum the viscosity itself removes from the random field, and must be above rounding (so
  // the test of the central forms above can fail).
  using sluice::sim::ViscosityType;
  struct Case {
    ViscosityType v;
    sluice::sim::LaminarForm form;
    bool correction;
  };
  for (const Case& c : {Case{ViscosityType::Laminar, sluice::sim::LaminarForm::LoShao, false},
                        Case{ViscosityType::Laminar, sluice::sim::LaminarForm::Morris, false},
                        Case{ViscosityType::LaminarSps, sluice::sim::LaminarForm::LoShao, false},
                        Case{ViscosityType::Artificial, sluice::sim::LaminarForm::LoShao, true}}) {
    const Budget b = momentumBudget(2, c.v, c.correction,
                                    sluice::sim::DensityDiffusion::MolteniColagrossi, 0.0, c.form);
    EXPECT_LT(b.linear, 1e-5 * b.linearScale) << static_cast<int>(c.v);
    EXPECT_LT(b.angular / b.angularScale, 0.1 * b.dissipated) << static_cast<int>(c.v);
    EXPECT_GT(b.angular / b.angularScale, 1e-6) << static_cast<int>(c.v);
  }
}

TEST(Momentum, ParticleShiftingKeepsLinearMomentum) {
  // Shifting moves positions and leaves every velocity as it is: linear momentum is untouched.
  using sluice::sim::ViscosityType;
  for (auto s : {sluice::sim::ParticleShifting::Skillen, sluice::sim::ParticleShifting::Sun}) {
    const Budget b = momentumBudget(2, ViscosityType::Artificial, false,
                                    sluice::sim::DensityDiffusion::MolteniColagrossi, 0.0,
                                    sluice::sim::LaminarForm::LoShao, s);
    EXPECT_LT(b.linear, 1e-5 * b.linearScale) << static_cast<int>(s);
  }
}

TEST(Momentum, KernelCorrectionAndFourtakasDiffusionKeepLinearMomentum) {
  using sluice::sim::ViscosityType;
  for (int dim : {2, 3}) {
    const Budget b = momentumBudget(dim, ViscosityType::Artificial, true,
                                    sluice::sim::DensityDiffusion::Fourtakas, 0.1);
    EXPECT_LT(b.linear, 1e-5 * b.linearScale) << dim << "D";
  }
}
