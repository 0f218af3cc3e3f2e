#pragma once
/// @file
/// Sub-particle-scale (SPS) turbulence stress of Dalrymple & Rogers (2006), the large-eddy model
/// of SPHysics and DualSPHysics, with Favre averaging:
///     tau_ij / rho = nu_t (2 S_ij - (2/3) S_kk delta_ij) - (2/3) C_I Delta^2 |S|^2 delta_ij,
///     nu_t = (C_s Delta)^2 |S|,   |S| = sqrt(2 S_ij S_ij),   S = (grad v + grad v^T) / 2,
/// Delta = the particle spacing, C_s the Smagorinsky constant (0.12), C_I the Blin constant
/// (0.0066). The momentum equation gains sum_b m_b (tau_a/rho_a^2 + tau_b/rho_b^2) . grad_a W_ab.
/// With zero strain the stress is exactly zero and the model is the laminar one.

#include <Eigen/Core>
#include <cmath>

namespace sluice::sim {

/// tau / rho (m^2/s^2) of a velocity gradient G_ij = d v_i / d x_j, for C_s, C_I and Delta.
template <int Dim, class T>
Eigen::Matrix<T, Dim, Dim> spsStressOverDensity(const Eigen::Matrix<T, Dim, Dim>& gradV,
                                                T smagorinsky, T blin, T delta) {
  using Mat = Eigen::Matrix<T, Dim, Dim>;
  const Mat s = T(0.5) * (gradV + gradV.transpose());
  const T s2 = T(2) * s.cwiseProduct(s).sum();  // |S|^2
  const T nuT = smagorinsky * smagorinsky * delta * delta * std::sqrt(s2);
  const T iso = T(2) / T(3) * (nuT * s.trace() + blin * delta * delta * s2);
  return T(2) * nuT * s - iso * Mat::Identity();
}

}  // namespace sluice::sim
