#pragma once
/// @file
/// SPH smoothing kernels, normalised in 2D and 3D, compact support of radius 2h.
///
/// A kernel is a small value type templated on the dimension, built once from the smoothing
/// length h. It offers W(r) and the gradient factor F(r) = (1/r) dW/dr, so that
/// grad_a W_ab = F(|r_ab|) r_ab with r_ab = x_a - x_b. F stays finite at r = 0 for both kernels,
/// which keeps the pair loop free of a division by r. Every method is templated on the scalar so
/// that the solver evaluates pairs in float (or eight at a time, simd.h) and the tests in double.
///
/// Adding a kernel (Gaussian, quadratic, ...): a new struct with the same members, a new
/// KernelType in params.h and one more case in Simulation::create().

#include <numbers>

#include "sim/simd.h"

namespace sluice::sim {

/// Cubic B-spline of Monaghan & Lattanzio (1985), support 2h:
///   W(q) = sigma * (1 - 1.5 q^2 + 0.75 q^3)   for 0 <= q < 1
///   W(q) = sigma * 0.25 (2 - q)^3             for 1 <= q < 2,   q = r / h,
/// with sigma = 10 / (7 pi h^2) in 2D and 1 / (pi h^3) in 3D.
template <int Dim>
struct CubicSplineKernel {
  static_assert(Dim == 2 || Dim == 3, "2D or 3D only");
  static constexpr double kSupportRatio = 2.0;  ///< support radius / h
  static constexpr const char* kName = "cubic_spline";

  explicit CubicSplineKernel(double smoothingLength)
      : h(smoothingLength),
        invH(1.0 / smoothingLength),
        sigma(Dim == 2 ? 10.0 / (7.0 * std::numbers::pi * h * h)
                       : 1.0 / (std::numbers::pi * h * h * h)),
        gradScale(sigma / (h * h)) {}

  double supportRadius() const { return kSupportRatio * h; }

  /// W(r), in 1/m^Dim.
  template <class T>
  T value(T r) const {
    const T q = r * T(invH);
    const T a = T(2) - q;
    const T inner = T(1) - T(1.5) * q * q + T(0.75) * q * q * q;
    const T outer = T(0.25) * a * a * a;
    return T(sigma) * select(q < T(1), inner, select(q < T(2), outer, T(0)));
  }

  /// (1/r) dW/dr, in 1/m^(Dim+2); finite at r = 0.
  template <class T>
  T gradientFactor(T r) const {
    const T q = r * T(invH);
    const T a = T(2) - q;
    // dW/dr = sigma/h (-3 q + 2.25 q^2) inside, -0.75 sigma/h (2-q)^2 outside; divided by r = q h.
    const T inner = T(-3) + T(2.25) * q;
    const T outer = T(-0.75) * a * a / q;
    return T(gradScale) * select(q < T(1), inner, select(q < T(2), outer, T(0)));
  }

  double h, invH, sigma, gradScale;
};

/// Wendland C2 kernel (Wendland 1995), in the form of DualSPHysics, support 2h:
///   W(q) = alpha (1 - q/2)^4 (2 q + 1)   for 0 <= q < 2,
/// with alpha = 7 / (4 pi h^2) in 2D and 21 / (16 pi h^3) in 3D.
template <int Dim>
struct WendlandC2Kernel {
  static_assert(Dim == 2 || Dim == 3, "2D or 3D only");
  static constexpr double kSupportRatio = 2.0;
  static constexpr const char* kName = "wendland";

  explicit WendlandC2Kernel(double smoothingLength)
      : h(smoothingLength),
        invH(1.0 / smoothingLength),
        alpha(Dim == 2 ? 7.0 / (4.0 * std::numbers::pi * h * h)
                       : 21.0 / (16.0 * std::numbers::pi * h * h * h)),
        gradScale(alpha / (h * h)) {}

  double supportRadius() const { return kSupportRatio * h; }

  template <class T>
  T value(T r) const {
    const T q = r * T(invH);
    const T a = T(1) - T(0.5) * q;
    const T a2 = a * a;
    return select(q < T(2), T(alpha) * a2 * a2 * (T(2) * q + T(1)), T(0));
  }

  /// (1/r) dW/dr: dW/dr = alpha/h (-5 q)(1 - q/2)^3, divided by r = q h.
  template <class T>
  T gradientFactor(T r) const {
    const T q = r * T(invH);
    const T a = T(1) - T(0.5) * q;
    return select(q < T(2), T(-5) * T(gradScale) * a * a * a, T(0));
  }

  double h, invH, alpha, gradScale;
};

}  // namespace sluice::sim
