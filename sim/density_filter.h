#pragma once
/// @file
/// Density filters of weakly compressible SPH, applied every N steps to remove the
/// high-frequency density noise that the continuity equation accumulates:
/// - Shepard (zeroth order; Randles & Libersky 1996, as in SPHysics):
///     rho_a = sum_b m_b W_ab / sum_b (m_b / rho_b) W_ab,
///   which reproduces a constant density exactly.
/// - Moving least squares (first order; Dilts 1999, Colagrossi & Landrini 2003):
///     rho_a = sum_b m_b W^MLS_ab,   W^MLS_ab = (beta_0 + beta_1 . (x_a - x_b)) W_ab,
///     beta = A^-1 (1, 0, ...),  A = sum_b W_ab V_b [1, x_ab^T; x_ab, x_ab x_ab^T],  V_b =
///     m_b/rho_b,
///   which reproduces a linear density field exactly. Where A is singular or badly conditioned
///   (too few neighbours, a thin jet) the filter falls back to Shepard, as Colagrossi & Landrini
///   do.
/// Both sums include the particle itself (x_aa = 0, W_aa = W(0)). The functions work on one
/// particle and take its neighbours through a callback, so the solver (float records, cell
/// lists) and the tests (brute-force neighbours) share them. Arithmetic is double: the filter
/// runs once every N steps, not in the pair loop.

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>

namespace sluice::sim {

/// Shepard-filtered density of a particle. `forEachNeighbour(visit)` must call
/// visit(x_ab, W_ab, m_b, rho_b) for every neighbour b (not the particle itself);
/// selfW = W(0).
template <int Dim, class ForEach>
double shepardDensity(double selfW, double selfMass, double selfDensity,
                      ForEach&& forEachNeighbour) {
  double num = selfMass * selfW, den = selfMass / selfDensity * selfW;
  forEachNeighbour([&](const Eigen::Matrix<double, Dim, 1>&, double w, double m, double rho) {
    num += m * w;
    den += m / rho * w;
  });
  return num / den;
}

/// MLS-filtered density of a particle (same callback as shepardDensity()). Falls back to the
/// Shepard value when the moment matrix is too badly conditioned to invert reliably.
template <int Dim, class ForEach>
double mlsDensity(double selfW, double selfMass, double selfDensity, ForEach&& forEachNeighbour) {
  using Mat = Eigen::Matrix<double, Dim + 1, Dim + 1>;
  using Vec = Eigen::Matrix<double, Dim + 1, 1>;
  Mat a = Mat::Zero();
  a(0, 0) = selfMass / selfDensity * selfW;
  double shepardNum = selfMass * selfW;
  forEachNeighbour([&](const Eigen::Matrix<double, Dim, 1>& x, double w, double m, double rho) {
    Vec e;
    e[0] = 1.0;
    e.template tail<Dim>() = x;
    a += (w * m / rho) * (e * e.transpose());
    shepardNum += m * w;
  });
  const double shepard = shepardNum / a(0, 0);
  // The moments scale as a00 * (length)^k: normalise by the spread so the conditioning test is
  // dimensionless, then require a clearly invertible matrix.
  const double spread2 = a.diagonal().template tail<Dim>().sum() / a(0, 0);
  if (!(spread2 > 0.0)) return shepard;
  Vec scale;
  scale[0] = 1.0 / std::sqrt(a(0, 0));
  for (int d = 0; d < Dim; ++d)
    scale[d + 1] = 1.0 / std::sqrt(a(0, 0) * spread2 / Dim);
  const Mat normalised = scale.asDiagonal() * a * scale.asDiagonal();
  const auto lu = normalised.fullPivLu();
  // A full isotropic support gives a normalised matrix near the identity; a half support
  // (a flat free surface) still has determinant ~0.3. Below 1e-3 the solve amplifies noise.
  if (!(std::abs(lu.determinant()) > 1e-3)) return shepard;
  Vec rhs = Vec::Zero();
  rhs[0] = scale[0];
  const Vec beta = scale.asDiagonal() * lu.solve(rhs);
  double rhoNew = selfMass * beta[0] * selfW;
  forEachNeighbour([&](const Eigen::Matrix<double, Dim, 1>& x, double w, double m, double) {
    rhoNew += m * (beta[0] + beta.template tail<Dim>().dot(x)) * w;
  });
  return std::isfinite(rhoNew) && rhoNew > 0.0 ? rhoNew : shepard;
}

}  // namespace sluice::sim
