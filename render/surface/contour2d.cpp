// 2D water region by marching squares over the tagging density field (see contour2d.h).

#include "render/surface/contour2d.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "common/errors.h"
#include "render/surface/poly6.h"
#include "render/surface/tagging.h"

namespace sluice::surface {
using detail::formatNumber;
using detail::poly6;

std::vector<std::string> ContourParams::validate() const {
  std::vector<std::string> errors;
  if (!(std::isfinite(cellRatio) && cellRatio >= 0.05 && cellRatio <= 1.0))
    errors.push_back("/surface/contour_cell_ratio: must be in [0.05, 1], got " +
                     formatNumber(cellRatio));
  if (!(std::isfinite(supportRatio) && supportRatio >= 1.0 && supportRatio <= 4.0))
    errors.push_back("/surface/tag_support_ratio: must be in [1, 4], got " +
                     formatNumber(supportRatio));
  return errors;
}

render::Mesh contourRegion2d(const sim::ParticleFrame& frame, const ContourParams& params,
                             ContourStats* stats) {
  if (auto errors = params.validate(); !errors.empty()) throw InputError(std::move(errors));
  ContourStats local;
  ContourStats& st = stats ? *stats : local;
  st = ContourStats{};
  render::Mesh mesh;
  if (frame.positions.empty()) return mesh;
  if (frame.dimension != 2)
    throw Error("2D contour needs a 2D frame, got dimension " + std::to_string(frame.dimension));
  if (!(std::isfinite(frame.spacing) && frame.spacing > 0.0))
    throw InputError("2D contour: particle spacing must be > 0, got " +
                     formatNumber(frame.spacing));

  const double dp = frame.spacing;
  const double cell = params.cellRatio * dp;
  const double support = params.supportRatio * dp;
  const double discRadius = 0.5 * dp;
  const double norm = 1.0 / latticeDensity(2, params.supportRatio);
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  for (std::size_t i = 0; i < frame.positions.size(); ++i) {
    const auto& p = frame.positions[i];
    if (!p.allFinite())
      throw NumericalError("2D contour: particle " + std::to_string(i) +
                           " has a non-finite position");
    for (int a = 0; a < 2; ++a) {
      lo[a] = std::min(lo[a], double(p[a]));
      hi[a] = std::max(hi[a], double(p[a]));
    }
  }
  const double margin = support + 2.0 * cell;
  const double x0 = lo[0] - margin, y0 = lo[1] - margin;
  const long nx = static_cast<long>(std::ceil((hi[0] - lo[0] + 2 * margin) / cell)) + 1;
  const long ny = static_cast<long>(std::ceil((hi[1] - lo[1] + 2 * margin) / cell)) + 1;
  if (nx * ny > 400L * 1000 * 1000)
    throw InputError("2D contour: the particles spread over more than 4e8 grid nodes");
  st.gridNodes = static_cast<std::size_t>(nx * ny);

  // Density and distance to the nearest particle at every node, splatted particle by particle
  // in frame order (deterministic sums).
  std::vector<double> density(nx * ny, 0.0);
  std::vector<double> nearest(nx * ny, 1e300);
  const long reach = static_cast<long>(std::ceil(support / cell));
  for (const auto& p : frame.positions) {
    const long ci = static_cast<long>(std::lround((p.x() - x0) / cell));
    const long cj = static_cast<long>(std::lround((p.y() - y0) / cell));
    for (long j = std::max(0L, cj - reach); j <= std::min(ny - 1, cj + reach); ++j) {
      for (long i = std::max(0L, ci - reach); i <= std::min(nx - 1, ci + reach); ++i) {
        const double dx = x0 + i * cell - p.x(), dy = y0 + j * cell - p.y();
        const double d = std::sqrt(dx * dx + dy * dy);
        density[j * nx + i] += poly6(d * d / (support * support));
        nearest[j * nx + i] = std::min(nearest[j * nx + i], d);
      }
    }
  }
  // Inside where either term is >= 0: a continuous field, so edge interpolation is well defined.
  std::vector<double> g(nx * ny);
  for (long k = 0; k < nx * ny; ++k)
    g[k] = std::max(density[k] * norm - 0.5, 0.5 * (discRadius - nearest[k]) / dp);

  const auto addVertex = [&](double x, double y) {
    mesh.vertices.emplace_back(static_cast<float>(x), static_cast<float>(y), 0.0f);
    mesh.normals.emplace_back(0.0f, 0.0f, 1.0f);
    return static_cast<std::uint32_t>(mesh.vertices.size() - 1);
  };
  double area = 0.0;
  const auto fan = [&](const std::vector<std::pair<double, double>>& poly) {
    if (poly.size() < 3) return;
    std::vector<std::uint32_t> ids;
    for (const auto& [x, y] : poly)
      ids.push_back(addVertex(x, y));
    for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
      mesh.triangles.push_back({ids[0], ids[k], ids[k + 1]});
      area += 0.5 * ((poly[k].first - poly[0].first) * (poly[k + 1].second - poly[0].second) -
                     (poly[k + 1].first - poly[0].first) * (poly[k].second - poly[0].second));
    }
  };
  std::vector<std::pair<double, double>> poly;
  for (long j = 0; j + 1 < ny; ++j) {
    long runStart = -1;  // first cell of the current run of full cells
    for (long i = 0; i + 1 < nx; ++i) {
      const long c[4] = {j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i};
      const double cx[4] = {x0 + i * cell, x0 + (i + 1) * cell, x0 + (i + 1) * cell, x0 + i * cell};
      const double cy[4] = {y0 + j * cell, y0 + j * cell, y0 + (j + 1) * cell, y0 + (j + 1) * cell};
      const bool full = g[c[0]] >= 0 && g[c[1]] >= 0 && g[c[2]] >= 0 && g[c[3]] >= 0;
      if (full) {
        if (runStart < 0) runStart = i;
        continue;
      }
      if (runStart >= 0) {
        fan({{x0 + runStart * cell, cy[0]},
             {cx[0], cy[0]},
             {cx[0], cy[2]},
             {x0 + runStart * cell, cy[2]}});
        runStart = -1;
      }
      // The corners counter-clockwise, keeping the inside ones and the crossings between.
      poly.clear();
      for (int k = 0; k < 4; ++k) {
        const int n = (k + 1) % 4;
        const double a = g[c[k]], b = g[c[n]];
        if (a >= 0) poly.emplace_back(cx[k], cy[k]);
        if ((a >= 0) != (b >= 0)) {
          const double t = a / (a - b);
          poly.emplace_back(cx[k] + t * (cx[n] - cx[k]), cy[k] + t * (cy[n] - cy[k]));
        }
      }
      fan(poly);
    }
    if (runStart >= 0) {
      const double yb = y0 + j * cell, yt = y0 + (j + 1) * cell;
      fan({{x0 + runStart * cell, yb},
           {x0 + (nx - 1) * cell, yb},
           {x0 + (nx - 1) * cell, yt},
           {x0 + runStart * cell, yt}});
    }
  }
  st.triangles = mesh.triangles.size();
  st.area = area;
  return mesh;
}

}  // namespace sluice::surface
