#pragma once
/// @file
/// Equations of state for weakly compressible SPH, chosen by SimParams::eos:
/// - Tait (Monaghan 1994; Batchelor 1967): p = B ((rho / rho0)^gamma - 1), B = c0^2 rho0 / gamma,
///   so that the speed of sound at rest is c0. gamma = 7 is the usual value for water and gets
///   an exact multiplication chain instead of pow().
/// - linear (Morris et al. 1997; the first-order expansion of Tait): p = c0^2 (rho - rho0).
/// The EOS runs once per particle per force evaluation, never per pair, so its one branch on the
/// kind costs nothing measurable.

#include <cmath>

#include "sim/params.h"

namespace sluice::sim {

struct Eos {
  Eos() = default;
  Eos(double restDensity, double soundSpeed, double exponent,
      EquationOfState equation = EquationOfState::Tait)
      : rho0(restDensity),
        c0(soundSpeed),
        gamma(exponent),
        b(soundSpeed * soundSpeed * restDensity / exponent),
        c02(soundSpeed * soundSpeed),
        gammaIsSeven(exponent == 7.0),
        linear(equation == EquationOfState::Linear) {}

  /// Pressure in Pa of density rho (kg/m^3).
  template <class T>
  T pressure(T rho) const {
    if (linear) return T(c02) * (rho - T(rho0));
    const T x = rho / T(rho0);
    if (gammaIsSeven) {
      const T x2 = x * x;
      return T(b) * (x2 * x2 * x2 * x - T(1));
    }
    return T(b) * (std::pow(x, T(gamma)) - T(1));
  }

  /// Density of pressure p (the inverse), for hydrostatic initial states.
  double density(double p) const {
    if (linear) return rho0 + p / c02;
    return rho0 * std::pow(1.0 + p / b, 1.0 / gamma);
  }

  double rho0 = 1000.0;  ///< kg/m^3
  double c0 = 0.0;       ///< m/s
  double gamma = 7.0;
  double b = 0.0;    ///< Pa (Tait)
  double c02 = 0.0;  ///< m^2/s^2 (linear)
  bool gammaIsSeven = true;
  bool linear = false;
};

/// The former name, kept for source compatibility.
using TaitEos = Eos;

}  // namespace sluice::sim
