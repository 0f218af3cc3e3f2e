// Kernel properties: normalisation, zero net gradient, the gradient's first moment, compact
// support, symmetry and the analytic gradient against a central finite difference.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>

#include "sim/kernels.h"

namespace {

using sluice::sim::CubicSplineKernel;
using sluice::sim::GaussianKernel;
using sluice::sim::QuadraticKernel;
using sluice::sim::WendlandC2Kernel;

template <class T>
class KernelTest : public ::testing::Test {};

template <int D, template <int> class K>
struct Pick {
  static constexpr int kDim = D;
  using Kernel = K<D>;
};
using Kernels =
    ::testing::Types<Pick<2, CubicSplineKernel>, Pick<3, CubicSplineKernel>,
                     Pick<2, WendlandC2Kernel>, Pick<3, WendlandC2Kernel>, Pick<2, GaussianKernel>,
                     Pick<3, GaussianKernel>, Pick<2, QuadraticKernel>, Pick<3, QuadraticKernel>>;
TYPED_TEST_SUITE(KernelTest, Kernels);

// Midpoint quadrature over the support cube on a lattice of `perH` cells per h, shifted by an
// arbitrary offset so that lattice symmetry cannot hide an error in the gradient.
struct Moments {
  double integral = 0;                                    // int W dV
  Eigen::Vector3d netGradient = Eigen::Vector3d::Zero();  // int grad W dV
  Eigen::Matrix3d firstMoment = Eigen::Matrix3d::Zero();  // int r (x) grad W dV
};

template <int Dim, class K>
Moments integrate(const K& kernel, int perH) {
  const double h = kernel.h;
  const double dx = h / perH;
  const int n = 2 * static_cast<int>(std::ceil(K::kSupportRatio * perH)) + 2;
  const Eigen::Vector3d offset(0.31 * dx, 0.17 * dx, 0.43 * dx);
  const double dv = std::pow(dx, Dim);
  Moments m;
  const int nz = Dim == 3 ? n : 1;
  for (int k = 0; k < nz; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        Eigen::Vector3d r((i - n / 2 + 0.5) * dx, (j - n / 2 + 0.5) * dx,
                          Dim == 3 ? (k - n / 2 + 0.5) * dx : 0.0);
        r += offset;
        if (Dim == 2) r.z() = 0.0;
        const double d = r.norm();
        m.integral += kernel.value(d) * dv;
        const Eigen::Vector3d grad = kernel.gradientFactor(d) * r;
        m.netGradient += grad * dv;
        m.firstMoment += r * grad.transpose() * dv;
      }
    }
  }
  return m;
}

TYPED_TEST(KernelTest, IntegratesToOneWithZeroNetGradient) {
  constexpr int kDim = TypeParam::kDim;
  for (double h : {0.013, 1.0}) {
    const typename TypeParam::Kernel kernel(h);
    // The Gaussian's support is 3h: fewer cells per h keep the 3D cost the same.
    const int perH =
        TypeParam::Kernel::kSupportRatio > 2.0 ? (kDim == 2 ? 40 : 16) : (kDim == 2 ? 60 : 24);
    const Moments m = integrate<kDim>(kernel, perH);
    // Midpoint rule on a smooth compact kernel: error well below 1e-3 at these resolutions.
    EXPECT_NEAR(m.integral, 1.0, 1e-3) << "h = " << h;
    // int grad W = 0 (compact support); scaled by h to be dimensionless.
    EXPECT_LT(m.netGradient.norm() * h, 1e-3) << "h = " << h;
    // int r_i dW/dx_j = -delta_ij: the gradient is normalised consistently with W.
    for (int a = 0; a < kDim; ++a) {
      for (int b = 0; b < kDim; ++b) {
        EXPECT_NEAR(m.firstMoment(a, b), a == b ? -1.0 : 0.0, 2e-3) << a << "," << b;
      }
    }
  }
}

TYPED_TEST(KernelTest, CompactSupport) {
  const double h = 0.02;
  const typename TypeParam::Kernel kernel(h);
  const double s = TypeParam::Kernel::kSupportRatio;
  EXPECT_DOUBLE_EQ(kernel.supportRadius(), s * h);
  EXPECT_GT(kernel.value(0.0), 0.0);
  EXPECT_GT(kernel.value((s - 0.01) * h), 0.0);
  EXPECT_LT(kernel.gradientFactor((s - 0.01) * h), 0.0);
  for (double q : {s, s + 1e-4, s + 0.5, 10.0}) {
    EXPECT_EQ(kernel.value(q * h), 0.0) << q;
    EXPECT_EQ(kernel.gradientFactor(q * h), 0.0) << q;
  }
  // Continuous at the support edge: W(s h - e) -> 0 (linearly for the Gaussian, whose slope at
  // the cut is 6 e^-9 sigma / h: 2e-9 of W(0) at e = 1e-6 s h; quadratically or faster else).
  EXPECT_LT(kernel.value(s * h * (1 - 1e-6)), 1e-8 * kernel.value(0.0));
  // Float evaluation agrees with double.
  EXPECT_NEAR(kernel.value(0.7f * static_cast<float>(h)), kernel.value(0.7 * h),
              1e-5 * kernel.value(0.0));
}

TYPED_TEST(KernelTest, SymmetricAndMonotone) {
  const double h = 0.05;
  const typename TypeParam::Kernel kernel(h);
  const Eigen::Vector3d rab(0.031, -0.017, TypeParam::kDim == 3 ? 0.022 : 0.0);
  const Eigen::Vector3d rba = -rab;
  EXPECT_DOUBLE_EQ(kernel.value(rab.norm()), kernel.value(rba.norm()));
  // grad_a W_ab = -grad_b W_ba: equal and opposite pair forces.
  const Eigen::Vector3d ga = kernel.gradientFactor(rab.norm()) * rab;
  const Eigen::Vector3d gb = kernel.gradientFactor(rba.norm()) * rba;
  EXPECT_LT((ga + gb).norm(), 1e-12 * ga.norm());
  double last = kernel.value(0.0);
  for (int i = 1; i <= static_cast<int>(100 * TypeParam::Kernel::kSupportRatio); ++i) {
    const double w = kernel.value(i * 0.01 * h);
    EXPECT_LE(w, last) << "W must not increase with r, i = " << i;
    EXPECT_GE(w, 0.0);
    last = w;
  }
}

TYPED_TEST(KernelTest, GradientMatchesFiniteDifference) {
  const double h = 0.01;
  const typename TypeParam::Kernel kernel(h);
  const double e = 1e-7 * h;
  for (double q = 0.05; q < TypeParam::Kernel::kSupportRatio - 0.001; q += 0.0731) {
    const double r = q * h;
    const double fd = (kernel.value(r + e) - kernel.value(r - e)) / (2 * e);
    const double analytic = kernel.gradientFactor(r) * r;
    EXPECT_NEAR(analytic, fd,
                1e-6 * std::abs(kernel.gradientFactor(0.5 * h) * h) + 1e-6 * std::abs(fd))
        << "q = " << q;
  }
  // F = (1/r) dW/dr stays finite at r = 0 (dW/dr -> 0 linearly, except for the quadratic
  // kernel, whose F is evaluated at q >= 1e-6), so the self pair of a padded SIMD lane is 0.
  EXPECT_TRUE(std::isfinite(kernel.gradientFactor(0.0)));
  EXPECT_LT(kernel.gradientFactor(0.0), 0.0);
}

}  // namespace
