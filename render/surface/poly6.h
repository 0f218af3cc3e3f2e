#pragma once
/// @file
/// Small helpers shared by the stages of render/surface (tagging, 2D contour, the level set's row
/// kernels). Internal: not part of the module's public API.

#include <sstream>
#include <string>

/// Marks a function to be compiled twice, for AVX2 and for the baseline, the one for this CPU
/// picked at load time (GCC / Clang target_clones, an ifunc): the row kernels double their vector
/// width on AVX2 and keep their values (the same IEEE operations per lane, no fusion:
/// -ffp-contract=off on the files that use it), so every CPU computes the same results.
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define SLUICE_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define SLUICE_VECTOR_CLONES
#endif

namespace sluice::surface::detail {

/// Poly6 kernel shape (1 - q^2)^3, q = r / support (Mueller, Charypar & Gross 2003), without its
/// normalisation: callers divide densities by the lattice value, so the constant cancels. A
/// function of q^2, so no square root per pair (Wendland C2 needed one: 1.6x slower in tagging).
inline double poly6(double q2) {
  if (q2 >= 1.0) return 0.0;
  const double a = 1.0 - q2;
  return a * a * a;
}

/// A number as the validation messages print it.
inline std::string formatNumber(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace sluice::surface::detail
