#pragma once
/// @file
/// The per-particle updates of the four time integrators (SimParams::integrator), written once
/// for the solver (double positions, float velocities and densities) and for the order-of-
/// accuracy tests (plain doubles). The solver calls them particle by particle; the sequencing
/// of force evaluations around them is in WcsphSolver::stepImpl() and described in
/// docs/solver.md. Rates: a = dv/dt, d = drho/dt, evaluated at the state named by the suffix.
///
/// - Symplectic position Verlet (Leimkuhler 1996, DualSPHysics): predictHalf(), then rates at
///   the half step, then symplecticCorrect().
/// - Predictor-corrector (Monaghan 1989, SPHysics): predictHalf(), rates at the prediction,
///   then predictorCorrectorCorrect(): phi^{n+1/2} = phi^n + dt/2 rate*, phi^{n+1} =
///   2 phi^{n+1/2} - phi^n.
/// - Verlet (Verlet 1967, SPHysics): one evaluation per step, verletStep(); every N-th step an
///   Euler step (euler = true) decouples the odd and even steps of the leapfrog.
/// - Beeman (Beeman 1976, predictor-corrector form): beemanPredict(), rates at the prediction,
///   beemanCorrect().

#include <type_traits>

namespace sluice::sim::integration {

template <class V>
struct ScalarOf {
  using type = typename V::Scalar;
};
template <class V>
requires std::is_arithmetic_v<V>
struct ScalarOf<V> {
  using type = V;
};

/// A velocity-like vector as a position-like one (float -> double in the solver).
template <class X, class V>
X toPosition(const V& v) {
  if constexpr (std::is_arithmetic_v<V>) {
    return static_cast<X>(v);
  } else {
    return v.template cast<typename ScalarOf<X>::type>();
  }
}

template <class X, class V, class R>
struct State {
  X x;    ///< position
  V v;    ///< velocity
  R rho;  ///< density
};

/// Half step from the rates at t^n (symplectic and predictor-corrector predictor):
/// x* = x + dt/2 v, v* = v + dt/2 a, rho* = rho + dt/2 d.
template <class X, class V, class R>
State<X, V, R> predictHalf(const X& x, const V& v, R rho, const V& a, R d, double dt) {
  using S = typename ScalarOf<V>::type;
  const S h = static_cast<S>(0.5 * dt);
  return {x + (0.5 * dt) * toPosition<X>(v), v + h * a, rho + static_cast<R>(0.5 * dt) * d};
}

/// Symplectic density (DualSPHysics): rho^{n+1} = rho^n (2 - eps) / (2 + eps),
/// eps = -(d^{n+1/2} / rho^{n+1/2}) dt.
template <class R>
R symplecticDensity(R rho, R dHalf, R rhoHalf, double dt) {
  const R eps = -dHalf / rhoHalf * static_cast<R>(dt);
  return rho * (R(2) - eps) / (R(2) + eps);
}

/// Symplectic corrector: v^{n+1} = v^n + dt a^{n+1/2}, x^{n+1} = x^n + dt/2 (v^n + v^{n+1}).
template <class X, class V, class R>
State<X, V, R> symplecticCorrect(const X& x, const V& v, R rho, const V& aHalf, R dHalf, R rhoHalf,
                                 double dt) {
  using S = typename ScalarOf<V>::type;
  const V vNew = v + static_cast<S>(dt) * aHalf;
  return {x + (0.5 * dt) * toPosition<X>(v + vNew), vNew,
          symplecticDensity(rho, dHalf, rhoHalf, dt)};
}

/// Predictor-corrector density: rho^{n+1} = rho^n + dt d*.
template <class R>
R predictorCorrectorDensity(R rho, R dStar, double dt) {
  return rho + static_cast<R>(dt) * dStar;
}

/// Predictor-corrector (Monaghan 1989): with v^{n+1/2} = v^n + dt/2 a*,
/// v^{n+1} = v^n + dt a*, x^{n+1} = x^n + dt v^{n+1/2}, rho^{n+1} = rho^n + dt d*.
template <class X, class V, class R>
State<X, V, R> predictorCorrectorCorrect(const X& x, const V& v, R rho, const V& aStar, R dStar,
                                         double dt) {
  using S = typename ScalarOf<V>::type;
  const V vHalf = v + static_cast<S>(0.5 * dt) * aStar;
  return {x + dt * toPosition<X>(vHalf), v + static_cast<S>(dt) * aStar,
          predictorCorrectorDensity(rho, dStar, dt)};
}

/// Verlet density: rho^{n+1} = rho^{n-1} + (dt^{n-1} + dt^n) d^n, or rho^n + dt d^n (Euler).
template <class R>
R verletDensity(R rho, R rhoPrev, R d, double dt, double dtPrev, bool euler) {
  return euler ? rho + static_cast<R>(dt) * d : rhoPrev + static_cast<R>(dt + dtPrev) * d;
}

/// Verlet (SPHysics): x^{n+1} = x^n + dt v^n + dt^2/2 a^n,
/// v^{n+1} = v^{n-1} + (dt^{n-1} + dt^n) a^n (= 2 dt a^n at a constant step), or the Euler step
/// v^{n+1} = v^n + dt a^n when `euler`.
template <class X, class V, class R>
State<X, V, R> verletStep(const X& x, const V& v, const V& vPrev, R rho, R rhoPrev, const V& a, R d,
                          double dt, double dtPrev, bool euler) {
  using S = typename ScalarOf<V>::type;
  const X xNew = x + dt * toPosition<X>(v) + (0.5 * dt * dt) * toPosition<X>(a);
  const V vNew = euler ? V(v + static_cast<S>(dt) * a) : V(vPrev + static_cast<S>(dt + dtPrev) * a);
  return {xNew, vNew, verletDensity(rho, rhoPrev, d, dt, dtPrev, euler)};
}

/// Beeman predicted density: rho_p = rho^n + dt/2 (3 d^n - d^{n-1}).
template <class R>
R beemanPredictDensity(R rho, R d, R dPrev, double dt) {
  return rho + static_cast<R>(0.5 * dt) * (R(3) * d - dPrev);
}

/// Beeman corrected density: rho^{n+1} = rho^n + dt/12 (5 d* + 8 d^n - d^{n-1}).
template <class R>
R beemanCorrectDensity(R rho, R dStar, R d, R dPrev, double dt) {
  return rho + static_cast<R>(dt / 12.0) * (R(5) * dStar + R(8) * d - dPrev);
}

/// Beeman predictor: x^{n+1} = x^n + dt v^n + dt^2/6 (4 a^n - a^{n-1}) (final),
/// v_p = v^n + dt/2 (3 a^n - a^{n-1}), rho_p as beemanPredictDensity().
template <class X, class V, class R>
State<X, V, R> beemanPredict(const X& x, const V& v, R rho, const V& a, const V& aPrev, R d,
                             R dPrev, double dt) {
  using S = typename ScalarOf<V>::type;
  const V a4 = S(4) * a - aPrev;
  return {x + dt * toPosition<X>(v) + (dt * dt / 6.0) * toPosition<X>(a4),
          V(v + static_cast<S>(0.5 * dt) * (S(3) * a - aPrev)),
          beemanPredictDensity(rho, d, dPrev, dt)};
}

/// Beeman corrector: v^{n+1} = v^n + dt/12 (5 a* + 8 a^n - a^{n-1}); x^{n+1} from the predictor.
template <class X, class V, class R>
State<X, V, R> beemanCorrect(const X& xNew, const V& v, R rho, const V& aStar, const V& a,
                             const V& aPrev, R dStar, R d, R dPrev, double dt) {
  using S = typename ScalarOf<V>::type;
  return {xNew, V(v + static_cast<S>(dt / 12.0) * (S(5) * aStar + S(8) * a - aPrev)),
          beemanCorrectDensity(rho, dStar, d, dPrev, dt)};
}

}  // namespace sluice::sim::integration
