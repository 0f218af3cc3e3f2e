#pragma once
/// @file
/// Tait equation of state for weakly compressible SPH (Monaghan 1994; Batchelor 1967):
///   p = B ((rho / rho0)^gamma - 1),   B = c0^2 rho0 / gamma,
/// so that the speed of sound at rest is c0. gamma = 7 is the usual value for water and gets an
/// exact multiplication chain instead of pow(), since the EOS runs once per particle per force
/// evaluation.

#include <cmath>

namespace sluice::sim {

struct TaitEos {
  TaitEos() = default;
  TaitEos(double restDensity, double soundSpeed, double exponent)
      : rho0(restDensity),
        c0(soundSpeed),
        gamma(exponent),
        b(soundSpeed * soundSpeed * restDensity / exponent),
        gammaIsSeven(exponent == 7.0) {}

  /// Pressure in Pa of density rho (kg/m^3).
  template <class T>
  T pressure(T rho) const {
    const T x = rho / T(rho0);
    if (gammaIsSeven) {
      const T x2 = x * x;
      return T(b) * (x2 * x2 * x2 * x - T(1));
    }
    return T(b) * (std::pow(x, T(gamma)) - T(1));
  }

  /// Density of pressure p (the inverse), for hydrostatic initial states.
  double density(double p) const { return rho0 * std::pow(1.0 + p / b, 1.0 / gamma); }

  double rho0 = 1000.0;  ///< kg/m^3
  double c0 = 0.0;       ///< m/s
  double gamma = 7.0;
  double b = 0.0;  ///< Pa
  bool gammaIsSeven = true;
};

}  // namespace sluice::sim
