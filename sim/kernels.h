#pragma once
/// @file
/// SPH smoothing kernels, normalised in 2D and 3D, compact support of radius kSupportRatio * h
/// (2h, or 3h for the truncated Gaussian); the neighbour grid's cell size is supportRadius().
///
/// A kernel is a small value type templated on the dimension, built once from the smoothing
/// length h. It offers W(r) and the gradient factor F(r) = (1/r) dW/dr, so that
/// grad_a W_ab = F(|r_ab|) r_ab with r_ab = x_a - x_b. F stays finite at r = 0 for both kernels,
/// which keeps the pair loop free of a division by r. Every method is templated on the scalar so
/// that the solver evaluates pairs in float (or eight at a time, simd.h) and the tests in double.
///
/// Adding a kernel: a new struct with the same members, a new
/// KernelType in params.h and one more case in Simulation::create().

#include <cmath>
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

/// Gaussian kernel truncated at q = 3 (Monaghan 1992; Liu & Liu 2003), shifted so that it is
/// continuous at the cut and renormalised over the ball of radius 3h:
///   W(q) = sigma (exp(-q^2) - exp(-9))   for 0 <= q < 3,
/// with sigma = 1 / (pi h^2 (1 - 10 e^-9)) in 2D and
/// sigma = 1 / (h^3 (pi^1.5 erf(3) - 42 pi e^-9)) in 3D (the exact integrals of the shifted
/// profile). The truncation removes 1.2e-4 of the untruncated peak; the gradient jumps by
/// 6 sigma e^-9 / h at the cut, far below float noise in the pair sums.
template <int Dim>
struct GaussianKernel {
  static_assert(Dim == 2 || Dim == 3, "2D or 3D only");
  static constexpr double kSupportRatio = 3.0;
  static constexpr const char* kName = "gaussian";

  explicit GaussianKernel(double smoothingLength)
      : h(smoothingLength),
        invH(1.0 / smoothingLength),
        cut(std::exp(-9.0)),
        sigma(Dim == 2 ? 1.0 / (std::numbers::pi * h * h * (1.0 - 10.0 * std::exp(-9.0)))
                       : 1.0 / (h * h * h *
                                (std::pow(std::numbers::pi, 1.5) * std::erf(3.0) -
                                 42.0 * std::numbers::pi * std::exp(-9.0)))),
        gradScale(-2.0 * sigma / (h * h)) {}

  double supportRadius() const { return kSupportRatio * h; }

  template <class T>
  T value(T r) const {
    const T q = r * T(invH);
    return select(q < T(3), T(sigma) * (kernelExp(-q * q) - T(cut)), T(0));
  }

  /// (1/r) dW/dr = -2 sigma exp(-q^2) / h^2, finite at r = 0.
  template <class T>
  T gradientFactor(T r) const {
    const T q = r * T(invH);
    return select(q < T(3), T(gradScale) * kernelExp(-q * q), T(0));
  }

  double h, invH, cut, sigma, gradScale;
};

/// Quadratic kernel of Johnson, Stryk & Beissel (1996), support 2h:
///   W(q) = sigma (3/16 q^2 - 3/4 q + 3/4) = sigma 3/16 (2 - q)^2   for 0 <= q < 2,
/// with sigma = 2 / (pi h^2) in 2D and 5 / (4 pi h^3) in 3D. Its slope does not vanish at
/// r = 0 (dW/dr = -3/4 sigma / h), so (1/r) dW/dr is evaluated at q >= 1e-6: the self pair of
/// the padded SIMD lanes (r = 0, v_ab = 0) then still adds an exact zero, never 0 * inf.
template <int Dim>
struct QuadraticKernel {
  static_assert(Dim == 2 || Dim == 3, "2D or 3D only");
  static constexpr double kSupportRatio = 2.0;
  static constexpr const char* kName = "quadratic";

  explicit QuadraticKernel(double smoothingLength)
      : h(smoothingLength),
        invH(1.0 / smoothingLength),
        sigma(Dim == 2 ? 2.0 / (std::numbers::pi * h * h)
                       : 5.0 / (4.0 * std::numbers::pi * h * h * h)),
        gradScale(sigma / (h * h)) {}

  double supportRadius() const { return kSupportRatio * h; }

  template <class T>
  T value(T r) const {
    const T q = r * T(invH);
    const T a = T(2) - q;
    return select(q < T(2), T(sigma) * T(0.1875) * a * a, T(0));
  }

  /// (1/r) dW/dr = sigma / h^2 (3/8 - 3 / (4 q)).
  template <class T>
  T gradientFactor(T r) const {
    const T q0 = r * T(invH);
    const T q = select(q0 < T(1e-6), T(1e-6), q0);
    return select(q0 < T(2), T(gradScale) * (T(0.375) - T(0.75) / q), T(0));
  }

  double h, invH, sigma, gradScale;
};

}  // namespace sluice::sim
