// Order of accuracy of the four time integrators (sim/integrators.h), on a one-particle ODE:
// a harmonic oscillator x'' = -w^2 x for position and velocity, and an exponential decay
// drho/dt = -k rho for the density (exact: x = cos(w t), v = -w sin(w t), rho = exp(-k t)).
// The stage sequence below is the solver's (WcsphSolver::stepImpl): rates at t^n, the
// integrator's prediction, rates at the prediction (not for Verlet), the correction. The global
// error at t = 2 s is measured at dt, dt/2, dt/4; the ratio when halving dt must be 2^order.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/integrators.h"
#include "sim/params.h"

namespace {

namespace in = sluice::sim::integration;
using sluice::sim::Integrator;

constexpr double kW = 2.0, kK = 0.7, kEnd = 2.0;
double acc(double x) {
  return -kW * kW * x;
}
double drho(double rho) {
  return -kK * rho;
}

struct Errors {
  double x = 0, v = 0, rho = 0;
};

Errors run(Integrator scheme, int steps, int eulerEvery) {
  const double dt = kEnd / steps;
  double x = 1, v = 0, rho = 1;
  double vPrev = v, rhoPrev = rho, aPrev = acc(x), dPrev = drho(rho);
  for (int n = 0; n < steps; ++n) {
    const double a = acc(x), d = drho(rho);  // rates at t^n
    in::State<double, double, double> s{};
    switch (scheme) {
      case Integrator::Symplectic: {
        const auto h = in::predictHalf(x, v, rho, a, d, dt);
        s = in::symplecticCorrect(x, v, rho, acc(h.x), drho(h.rho), h.rho, dt);
        break;
      }
      case Integrator::PredictorCorrector: {
        const auto h = in::predictHalf(x, v, rho, a, d, dt);
        s = in::predictorCorrectorCorrect(x, v, rho, acc(h.x), drho(h.rho), dt);
        break;
      }
      case Integrator::Verlet: {
        const bool euler = n % eulerEvery == 0;
        s = in::verletStep(x, v, vPrev, rho, rhoPrev, a, d, dt, dt, euler);
        break;
      }
      case Integrator::Beeman: {
        if (n == 0) {
          aPrev = a;
          dPrev = d;
        }
        const auto p = in::beemanPredict(x, v, rho, a, aPrev, d, dPrev, dt);
        s = in::beemanCorrect(p.x, v, rho, acc(p.x), a, aPrev, drho(p.rho), d, dPrev, dt);
        break;
      }
    }
    vPrev = v;
    rhoPrev = rho;
    aPrev = a;
    dPrev = d;
    x = s.x;
    v = s.v;
    rho = s.rho;
  }
  return {std::abs(x - std::cos(kW * kEnd)), std::abs(v + kW * std::sin(kW * kEnd)),
          std::abs(rho - std::exp(-kK * kEnd))};
}

// Observed order log2(e(dt) / e(dt/2)) for each quantity, from the two finest pairs.
void expectOrder(Integrator scheme, double order, int eulerEvery = 1 << 30, double tol = 0.15,
                 double densityOrder = -1.0) {
  if (densityOrder < 0) densityOrder = order;
  const Errors e1 = run(scheme, 200, eulerEvery), e2 = run(scheme, 400, eulerEvery),
               e3 = run(scheme, 800, eulerEvery);
  auto check = [&](const char* what, double a, double b, double c, double expected) {
    const double p1 = std::log2(a / b), p2 = std::log2(b / c);
    EXPECT_NEAR(p1, expected, tol) << what << ": errors " << a << " " << b << " " << c;
    EXPECT_NEAR(p2, expected, tol) << what << ": errors " << a << " " << b << " " << c;
    // And small in absolute terms: a wrong formula of the right order would not be.
    EXPECT_LT(c, 1e-3) << what;
  };
  check("position", e1.x, e2.x, e3.x, order);
  check("velocity", e1.v, e2.v, e3.v, order);
  check("density", e1.rho, e2.rho, e3.rho, densityOrder);
}

TEST(Integrators, SymplecticIsSecondOrder) {
  expectOrder(Integrator::Symplectic, 2.0);
}

TEST(Integrators, PredictorCorrectorIsSecondOrder) {
  expectOrder(Integrator::PredictorCorrector, 2.0);
}

TEST(Integrators, VerletIsSecondOrderBetweenEulerSteps) {
  // Only the first step is an Euler step: the leapfrog itself is second order.
  expectOrder(Integrator::Verlet, 2.0);
}

TEST(Integrators, VerletWithPeriodicEulerStepStaysSecondOrder) {
  // The Euler step every N = 40 steps (SPHysics) has a local O(dt^2) velocity error, but the
  // leapfrog v^{n+1} = v^{n-1} + 2 dt a^n never reads that velocity into its own chain: it only
  // reaches the positions as dt * O(dt^2) per restart, so the method stays second order
  // (observed 1.77 and 1.89 at 200/400/800 steps: pre-asymptotic, hence the wider tolerance).
  expectOrder(Integrator::Verlet, 2.0, 40, 0.3);
  // The Euler steps cost accuracy, though: every step an Euler step is first order.
  const Errors euler = run(Integrator::Verlet, 400, 1);
  const Errors every40 = run(Integrator::Verlet, 400, 40);
  EXPECT_LT(every40.x, 0.1 * euler.x);
  const Errors euler2 = run(Integrator::Verlet, 800, 1);
  EXPECT_NEAR(std::log2(euler.x / euler2.x), 1.0, 0.15);
}

TEST(Integrators, BeemanIsThirdOrderAfterAConsistentStart) {
  // Beeman is third order, but its first step has no a^{n-1} and takes a^{-1} = a^0 (as the
  // solver does): a local O(dt^2) error that limits the global order to 2 unless the rate's
  // time derivative vanishes at t = 0. It does for the oscillator started at rest
  // (a' = -w^2 v = 0), so position and velocity show order 3; the density decay
  // (d' = k^2 rho != 0) shows the startup-limited order 2.
  expectOrder(Integrator::Beeman, 3.0, 1 << 30, 0.15, 2.0);
}

}  // namespace
