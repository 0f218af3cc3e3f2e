#pragma once
/// @file
/// Number formatting for error messages (params.cpp and boundary.cpp name offending values in
/// the same style).

#include <Eigen/Core>
#include <sstream>
#include <string>

namespace sluice::sim {

/// `v` with 6 significant digits, as iostreams print it by default.
inline std::string formatNumber(double v) {
  std::ostringstream s;
  s.precision(6);
  s << v;
  return s.str();
}

/// The first `dim` components of `v` as "[x, y]" or "[x, y, z]".
inline std::string formatVector(const Eigen::Vector3d& v, int dim) {
  std::string out = "[";
  for (int d = 0; d < dim; ++d)
    out += (d ? ", " : "") + formatNumber(v[d]);
  return out + "]";
}

}  // namespace sluice::sim
