// Viscosity models in the full solver: the laminar term of Lo & Shao (2002) against the
// continuum nu lap(u) on a sine shear, and the conservation properties of Price (2012): the
// pressure and artificial-viscosity pair forces act along r_ab, so they conserve linear and
// angular momentum to rounding; the laminar force acts along v_ab and conserves linear momentum
// only (its angular-momentum error is a known property of the model, not checked here).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "noisy_patch.h"
#include "sim/simulation.h"

namespace {

using sluice::sim::SimParams;
using sluice::sim::Simulation;
using sluice::sim::ViscosityType;

struct Momenta {
  Eigen::Vector2d linear = Eigen::Vector2d::Zero();
  double angular = 0, linearScale = 0, angularScale = 0;
};

Momenta momenta(const sluice::sim::ParticleFrame& f) {
  Momenta m;
  for (std::size_t i = 0; i < f.positions.size(); ++i) {
    const Eigen::Vector2d x = f.positions[i].head<2>().cast<double>() - Eigen::Vector2d(0.5, 0.5);
    const Eigen::Vector2d v = f.velocities[i].head<2>().cast<double>();
    m.linear += f.particleMass * v;
    m.angular += f.particleMass * (x.x() * v.y() - x.y() * v.x());
    m.linearScale += f.particleMass * v.norm();
    m.angularScale += f.particleMass * x.norm() * v.norm();
  }
  return m;
}

void randomise(Simulation& sim) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (std::size_t i = 0; i < sim.stats().fluidParticles; ++i)
    sim.setFluidVelocity(i, Eigen::Vector3d(u(rng), u(rng), 0.0));
}

TEST(Viscosity, ArtificialConservesLinearAndAngularMomentum) {
  SimParams p = sluice::test::noisyPatchParams();
  p.alpha = 0.2;
  const auto sim = Simulation::create(p);
  randomise(*sim);
  const Momenta m0 = momenta(sim->frame());
  for (int i = 0; i < 40; ++i)
    sim->step();
  const Momenta m1 = momenta(sim->frame());
  EXPECT_LT(m1.linearScale, 0.99 * m0.linearScale) << "the forces must really act";
  // Float pair arithmetic: 1e-5 of the scale is rounding; a non-central force term of the size
  // of the viscous one would change L by ~1e-2 of its scale over 40 steps.
  EXPECT_LT((m1.linear - m0.linear).norm(), 1e-5 * m0.linearScale);
  EXPECT_LT(std::abs(m1.angular - m0.angular), 1e-5 * m0.angularScale);
}

TEST(Viscosity, LaminarConservesLinearMomentum) {
  SimParams p = sluice::test::noisyPatchParams();
  p.viscosity = ViscosityType::Laminar;
  p.laminarViscosity = 1e-3;
  const auto sim = Simulation::create(p);
  randomise(*sim);
  const Momenta m0 = momenta(sim->frame());
  for (int i = 0; i < 40; ++i)
    sim->step();
  const Momenta m1 = momenta(sim->frame());
  EXPECT_LT(m1.linearScale, 0.99 * m0.linearScale);
  EXPECT_LT((m1.linear - m0.linear).norm(), 1e-5 * m0.linearScale);
}

// u_x = A sin(k y): the continuum acceleration is -nu k^2 u_x. The first step starts from
// uniform density (no pressure), so the velocity change over it is the viscous term.
double sineShearRatio(sluice::sim::LaminarForm form) {
  SimParams p = sluice::test::noisyPatchParams();
  p.viscosity = ViscosityType::Laminar;
  p.laminarViscosity = 2e-3;
  p.laminarForm = form;
  const auto sim = Simulation::create(p);
  const double amplitude = 0.01, k = 2.0 * std::numbers::pi / 0.2;
  const auto f0 = sim->frame();
  for (std::size_t i = 0; i < f0.positions.size(); ++i) {
    sim->setFluidVelocity(i, Eigen::Vector3d(amplitude * std::sin(k * f0.positions[i].y()), 0, 0));
  }
  sim->step();
  const double dt = sim->stats().lastTimeStep;
  const auto f1 = sim->frame();
  double num = 0, den = 0;
  int used = 0;
  for (std::size_t i = 0; i < f1.positions.size(); ++i) {
    const Eigen::Vector3f x = f0.positions[i];
    // Interior only: 4 h from the free edges, where the kernel support is full.
    const double margin = 4.0 * 1.3 * p.spacing;
    if (x.x() < 0.3 + margin || x.x() > 0.7 - margin || x.y() < 0.3 + margin ||
        x.y() > 0.7 - margin)
      continue;
    const double u = amplitude * std::sin(k * x.y());
    if (std::abs(u) < 0.5 * amplitude) continue;
    const double measured = (f1.velocities[i].x() - u) / dt;
    const double expected = -p.laminarViscosity * k * k * u;
    num += measured * expected;
    den += expected * expected;
    ++used;
  }
  EXPECT_GT(used, 50);
  std::printf("laminar form %d: measured / continuum acceleration %.4f\n", static_cast<int>(form),
              num / den);
  return num / den;
}

TEST(Viscosity, LaminarMatchesContinuumOnSineShear) {
  // Least-squares ratio of measured to continuum acceleration at kh = 0.41 on a lattice. Lo &
  // Shao and Morris (identical at uniform density) reach 0.986: 10 % catches a wrong factor 2
  // or sign. Monaghan's (2005) central form takes its shear viscosity from the factor 2 (d + 2),
  // exact for the continuous kernel integral; the lattice sum at h = 1.3 dp gives 0.854 of it
  // (a discretisation property of the form, docs/solver.md), bounded at 20 %.
  using sluice::sim::LaminarForm;
  for (LaminarForm form : {LaminarForm::LoShao, LaminarForm::Morris, LaminarForm::Monaghan}) {
    const double ratio = sineShearRatio(form);
    RecordProperty("ratio_" + std::to_string(static_cast<int>(form)), std::to_string(ratio));
    EXPECT_NEAR(ratio, 1.0, form == LaminarForm::Monaghan ? 0.2 : 0.1) << static_cast<int>(form);
  }
}

TEST(Viscosity, LaminarNeedsPositiveNu) {
  SimParams p = sluice::test::noisyPatchParams();
  p.viscosity = ViscosityType::Laminar;
  p.laminarViscosity = 0.0;
  const auto errors = p.validate();
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].find("/solver/viscosity/nu"), std::string::npos);
}

}  // namespace
