#pragma once
/// @file
/// Kernel gradient correction (Bonet & Lok 1999): a per-particle matrix L_a such that the
/// corrected gradient grad~_a W_ab = L_a grad_a W_ab differentiates every linear field exactly,
///     sum_b V_b (phi_b - phi_a) L_a grad_a W_ab = grad phi   for phi linear,
/// with L_a = M_a^-1, M_a = sum_b V_b grad_a W_ab (x_b - x_a)^T, V_b = m_b / rho_b.
/// With grad_a W_ab = F(r) r_ab this is M_a = -sum_b V_b F r_ab r_ab^T: symmetric, and the
/// identity for a full, regular support. At a free surface M_a is close to singular; there the
/// correction is not applied (L_a = I), as DualSPHysics does.

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>

namespace sluice::sim {

/// Correction matrix of one particle. `forEachNeighbour(visit)` must call
/// visit(x_ab, gradW_ab, V_b) for every neighbour b, with x_ab = x_a - x_b and gradW_ab the
/// uncorrected grad_a W_ab. Returns the identity when M_a is too badly conditioned (its
/// determinant below `minDeterminant`; M_a ~ I in the interior, ~0.5 on a face).
template <int Dim, class ForEach>
Eigen::Matrix<double, Dim, Dim> kernelCorrectionMatrix(ForEach&& forEachNeighbour,
                                                       double minDeterminant = 0.1) {
  using Mat = Eigen::Matrix<double, Dim, Dim>;
  Mat m = Mat::Zero();
  forEachNeighbour([&](const Eigen::Matrix<double, Dim, 1>& x,
                       const Eigen::Matrix<double, Dim, 1>& g,
                       double volume) { m -= volume * g * x.transpose(); });
  const double det = m.determinant();
  if (!(det > minDeterminant) || !std::isfinite(det)) return Mat::Identity();
  return m.inverse();
}

}  // namespace sluice::sim
