// Surface tagging by kernel density deficit (see docs/surface.md, "Surface tagging").

#include "render/surface/tagging.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <sstream>
#include <string>

#include "common/errors.h"
#include "render/surface/poly6.h"

namespace sluice::surface {
namespace {

using detail::formatNumber;
using detail::poly6;

/// Calls `visit(i, j, d2)` for every pair of particles i, j (including i == j) closer than
/// `radius`, i in parallel chunks, the j of one i in a fixed order; `visit` may write slot i only.
/// `only`, when given, limits the i to the particles with only[i] != 0.
template <class Visit>
void forEachNeighbour(const std::vector<Eigen::Vector3f>& positions, bool is3d, double radius,
                      Visit&& visit, const std::vector<std::uint8_t>* only = nullptr) {
  const std::size_t n = positions.size();
  if (n == 0) return;
  // Uniform grid of cells half a radius wide, particles sorted by cell (counting sort): the
  // neighbours of a particle are within two cells of its own. Half-radius cells scan 0.58x the
  // candidates of radius-wide ones (5^3 x 1/8 against 3^3 cells).
  Eigen::Vector3f lo = positions[0], hi = positions[0];
  for (const auto& p : positions) {
    if (!p.allFinite())
      throw NumericalError("surface tagging: a particle has a non-finite position");
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  constexpr long kReach = 2;
  const float inv = static_cast<float>(kReach / radius);
  std::array<long, 3> dims{};
  for (int a = 0; a < 3; ++a)
    dims[a] = static_cast<long>((hi[a] - lo[a]) * inv) + 1;
  if (!is3d) dims[2] = 1;
  const long cells = dims[0] * dims[1] * dims[2];
  if (cells > 1L << 31) throw InputError("surface tagging: particles spread over too many cells");
  const auto cellOf = [&](const Eigen::Vector3f& p) {
    long c[3];
    for (int a = 0; a < 3; ++a)
      c[a] = std::clamp(static_cast<long>((p[a] - lo[a]) * inv), 0L, dims[a] - 1);
    if (!is3d) c[2] = 0;
    return (c[2] * dims[1] + c[1]) * dims[0] + c[0];
  };
  std::vector<std::uint32_t> start(static_cast<std::size_t>(cells) + 1, 0);
  std::vector<std::uint32_t> cellIndex(n);
  for (std::size_t i = 0; i < n; ++i) {
    cellIndex[i] = static_cast<std::uint32_t>(cellOf(positions[i]));
    ++start[cellIndex[i] + 1];
  }
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<std::uint32_t> order(n);
  std::vector<Eigen::Vector3f> sorted(n);
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t slot = fill[cellIndex[i]]++;
      order[slot] = static_cast<std::uint32_t>(i);
      sorted[slot] = positions[i];
    }
  }
  const float radius2 = static_cast<float>(radius * radius);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& r) {
    for (std::size_t s = r.begin(); s < r.end(); ++s) {
      if (only && !(*only)[order[s]]) continue;
      const Eigen::Vector3f p = sorted[s];
      long c[3];
      for (int a = 0; a < 3; ++a)
        c[a] = std::clamp(static_cast<long>((p[a] - lo[a]) * inv), 0L, dims[a] - 1);
      const long z0 = is3d ? std::max(0L, c[2] - kReach) : 0,
                 z1 = is3d ? std::min(dims[2] - 1, c[2] + kReach) : 0;
      for (long z = z0; z <= z1; ++z) {
        for (long y = std::max(0L, c[1] - kReach); y <= std::min(dims[1] - 1, c[1] + kReach); ++y) {
          const long row = (z * dims[1] + y) * dims[0];
          const long x0 = std::max(0L, c[0] - kReach), x1 = std::min(dims[0] - 1, c[0] + kReach);
          // Cells x0..x1 of one row are contiguous in the sorted order.
          for (std::uint32_t t = start[row + x0]; t < start[row + x1 + 1]; ++t) {
            const float d2 = (sorted[t] - p).squaredNorm();
            if (d2 < radius2) visit(order[s], order[t], d2);
          }
        }
      }
    }
  });
}

}  // namespace

std::vector<std::string> TaggingParams::validate() const {
  std::vector<std::string> errors;
  if (!(std::isfinite(supportRatio) && supportRatio >= 1.0 && supportRatio <= 4.0))
    errors.push_back("/surface/tag_support_ratio: must be in [1, 4], got " +
                     formatNumber(supportRatio));
  if (!(std::isfinite(threshold) && threshold > 0.0 && threshold < 1.0))
    errors.push_back("/surface/tag_threshold: must be in (0, 1), got " + formatNumber(threshold));
  return errors;
}

double latticeDensity(int dimension, double supportRatio) {
  const int n = static_cast<int>(std::ceil(supportRatio));
  double sum = 0.0;
  for (int i = -n; i <= n; ++i) {
    for (int j = -n; j <= n; ++j) {
      for (int k = (dimension == 3 ? -n : 0); k <= (dimension == 3 ? n : 0); ++k) {
        sum += poly6(double(i * i + j * j + k * k) / (supportRatio * supportRatio));
      }
    }
  }
  return sum;
}

std::vector<float> relativeDensity(const sim::ParticleFrame& frame, const TaggingParams& params) {
  if (auto errors = params.validate(); !errors.empty()) throw InputError(std::move(errors));
  const std::size_t n = frame.positions.size();
  std::vector<float> out(n, 0.0f);
  if (n == 0) return out;
  if (!(std::isfinite(frame.spacing) && frame.spacing > 0.0))
    throw InputError("surface tagging: particle spacing must be > 0, got " +
                     formatNumber(frame.spacing));
  const bool is3d = frame.dimension == 3;
  const double support = params.supportRatio * frame.spacing;
  const double norm = 1.0 / latticeDensity(is3d ? 3 : 2, params.supportRatio);

  const float invSupport2 = static_cast<float>(1.0 / (support * support));
  // Partial sums per particle, in the helper's fixed neighbour order: deterministic.
  std::vector<double> sums(n, 0.0);
  forEachNeighbour(frame.positions, is3d, support, [&](std::uint32_t i, std::uint32_t, float d2) {
    sums[i] += poly6(d2 * invSupport2);
  });
  for (std::size_t i = 0; i < n; ++i)
    out[i] = static_cast<float>(sums[i] * norm);
  return out;
}

std::vector<std::uint8_t> tagSurface(const std::vector<float>& relative, double threshold) {
  std::vector<std::uint8_t> tags(relative.size());
  const float limit = static_cast<float>(1.0 - threshold);
  for (std::size_t i = 0; i < relative.size(); ++i)
    tags[i] = relative[i] < limit ? 1 : 0;
  return tags;
}

std::vector<std::uint8_t> tagSurface(const sim::ParticleFrame& frame, const TaggingParams& params) {
  return tagSurface(relativeDensity(frame, params), params.threshold);
}

}  // namespace sluice::surface

namespace sluice::surface {

std::vector<std::uint8_t> expandTags(const sim::ParticleFrame& frame,
                                     const std::vector<std::uint8_t>& tags, double radius) {
  if (tags.size() != frame.positions.size())
    throw Error("expandTags: " + std::to_string(tags.size()) + " tags for " +
                std::to_string(frame.positions.size()) + " particles");
  std::vector<std::uint8_t> out = tags;
  if (!(radius > 0.0)) return out;
  forEachNeighbour(frame.positions, frame.dimension == 3, radius,
                   [&](std::uint32_t i, std::uint32_t j, float) {
                     if (tags[j]) out[i] = 1;
                   });
  return out;
}

std::vector<std::uint8_t> isolatedParticles(const sim::ParticleFrame& frame, double radius,
                                            const std::vector<std::uint8_t>& candidates) {
  if (candidates.size() != frame.positions.size())
    throw Error("isolatedParticles: " + std::to_string(candidates.size()) + " candidates for " +
                std::to_string(frame.positions.size()) + " particles");
  std::vector<std::uint8_t> out(candidates.size());
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = candidates[i] != 0 ? 1 : 0;
  if (!(radius > 0.0) || std::none_of(out.begin(), out.end(), [](auto c) { return c != 0; }))
    return out;
  forEachNeighbour(
      frame.positions, frame.dimension == 3, radius,
      [&](std::uint32_t i, std::uint32_t j, float) {
        if (i != j) out[i] = 0;
      },
      &candidates);
  return out;
}

}  // namespace sluice::surface
