// Surface tagging by kernel density deficit (see docs/surface.md, "Surface tagging").

#include "render/surface/tagging.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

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

constexpr std::uint32_t kLanes = 8;  ///< partial sums of addRow

/// Uniform grid of cells half a radius wide over a set of particles, sorted by cell (counting
/// sort): the neighbours of a particle within `radius` are within two cells of its own.
/// Half-radius cells scan 0.58x the candidates of radius-wide ones (5^3 x 1/8 against 3^3 cells).
class CellGrid {
 public:
  static constexpr long kReach = 2;

  /// `coordinates`: also keep the sorted coordinates as separate arrays (xs, ys, zs; the density
  /// pass's row sums read them).
  CellGrid(const std::vector<Eigen::Vector3f>& positions, bool is3d, double radius,
           bool coordinates = false)
      : mIs3d(is3d), mRadius2(static_cast<float>(radius * radius)) {
    const std::size_t n = positions.size();
    // The bounds and every particle's cell in parallel (min and max are exact in any order);
    // the counting sort stays serial, so the order within a cell is the frame's.
    struct Bounds {
      Eigen::Vector3f lo, hi;
      bool finite;
    };
    const Bounds bounds = tbb::parallel_reduce(
        tbb::blocked_range<std::size_t>(0, n, 1 << 15), Bounds{positions[0], positions[0], true},
        [&](const auto& r, Bounds b) {
          for (std::size_t i = r.begin(); i < r.end(); ++i) {
            b.finite = b.finite && positions[i].allFinite();
            b.lo = b.lo.cwiseMin(positions[i]);
            b.hi = b.hi.cwiseMax(positions[i]);
          }
          return b;
        },
        [](const Bounds& a, const Bounds& b) {
          return Bounds{a.lo.cwiseMin(b.lo), a.hi.cwiseMax(b.hi), a.finite && b.finite};
        });
    if (!bounds.finite)
      throw NumericalError("surface tagging: a particle has a non-finite position");
    mLo = bounds.lo;
    const Eigen::Vector3f hi = bounds.hi;
    mInv = static_cast<float>(kReach / radius);
    for (int a = 0; a < 3; ++a)
      mDims[a] = static_cast<long>((hi[a] - mLo[a]) * mInv) + 1;
    if (!is3d) mDims[2] = 1;
    const long cells = mDims[0] * mDims[1] * mDims[2];
    if (cells > 1L << 31) throw InputError("surface tagging: particles spread over too many cells");
    mStart.assign(static_cast<std::size_t>(cells) + 1, 0);
    std::vector<std::uint32_t> cellIndex(n);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 15), [&](const auto& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i)
        cellIndex[i] = static_cast<std::uint32_t>(cellOf(positions[i]));
    });
    for (std::size_t i = 0; i < n; ++i)
      ++mStart[cellIndex[i] + 1];
    std::partial_sum(mStart.begin(), mStart.end(), mStart.begin());
    mOrder.resize(n);
    mSorted.resize(n);
    // Padded by a vector's width: the row sums read whole blocks of kLanes (the slots past a
    // row's end are multiplied by 0).
    if (coordinates)
      for (auto* v : {&mX, &mY, &mZ})
        v->assign(n + kLanes, 0.0f);
    std::vector<std::uint32_t> fill(mStart.begin(), mStart.end() - 1);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t slot = fill[cellIndex[i]]++;
      mOrder[slot] = static_cast<std::uint32_t>(i);
      mSorted[slot] = positions[i];
    }
    if (coordinates)
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 15), [&](const auto& r) {
        for (std::size_t s = r.begin(); s < r.end(); ++s) {
          mX[s] = mSorted[s].x();
          mY[s] = mSorted[s].y();
          mZ[s] = mSorted[s].z();
        }
      });
  }

  std::size_t size() const { return mOrder.size(); }
  /// The squared radius in float, as the scans compare it.
  float radius2() const { return mRadius2; }
  /// Frame index of the particle in sorted slot s.
  std::uint32_t order(std::size_t s) const { return mOrder[s]; }
  const Eigen::Vector3f& sorted(std::size_t s) const { return mSorted[s]; }
  /// The sorted positions' coordinates as separate arrays (kLanes elements of padding at the end;
  /// empty unless built with `coordinates`).
  const float* xs() const { return mX.data(); }
  const float* ys() const { return mY.data(); }
  const float* zs() const { return mZ.data(); }

  /// Calls `visit(slot, d2)` for every particle closer than the radius to `p` (itself included
  /// when it is one of the particles), in a fixed order, until `visit` returns true; returns
  /// whether it did.
  template <class Visit>
  bool scan(const Eigen::Vector3f& p, Visit&& visit) const {
    return forEachRange(
        p, [&](std::uint32_t begin, std::uint32_t end) { return scanSlots(p, begin, end, visit); });
  }

  /// Calls `rows(begin, end)` for the sorted slot ranges of the cells within reach of `p` (one
  /// range per row of cells; cells x0..x1 of a row are contiguous in the sorted order), in a fixed
  /// order, until `rows` returns true; returns whether it did.
  template <class Rows>
  [[gnu::always_inline]] bool forEachRange(const Eigen::Vector3f& p, Rows&& rows) const {
    long c[3];
    cellCoords(p, c);
    const long z0 = mIs3d ? std::max(0L, c[2] - kReach) : 0,
               z1 = mIs3d ? std::min(mDims[2] - 1, c[2] + kReach) : 0;
    for (long z = z0; z <= z1; ++z) {
      for (long y = std::max(0L, c[1] - kReach); y <= std::min(mDims[1] - 1, c[1] + kReach); ++y) {
        const long row = (z * mDims[1] + y) * mDims[0];
        const long x0 = std::max(0L, c[0] - kReach), x1 = std::min(mDims[0] - 1, c[0] + kReach);
        if (rows(mStart[row + x0], mStart[row + x1 + 1])) return true;
      }
    }
    return false;
  }

  /// Calls `rows(begin, end)` for the sorted slot ranges that can hold a particle within the
  /// radius of `p`, nearest rows first (the cell rows in order of their offset from p's row, each
  /// whole, a row the sphere misses skipped), until `rows` returns true; returns whether it did.
  /// Every particle closer than the radius is in one range, and the ranges are a fixed function
  /// of p: deterministic. The order lets a sum that only has to reach a bound stop early. (Rows
  /// cut to the chord of the sphere held a third fewer candidates, but the cut's square root per
  /// row cost more than they did in the vectorised row sums: the tag stage took a third longer.)
  template <class Rows>
  [[gnu::always_inline]] bool forEachRangeNearestFirst(const Eigen::Vector3f& p,
                                                       Rows&& rows) const {
    // (dy, dz) cell offsets of the 5 x 5 rows, by dy^2 + dz^2.
    static constexpr int kRows[25][2] = {
        {0, 0},  {-1, 0}, {1, 0},  {0, -1},  {0, 1},   {-1, -1}, {1, -1}, {-1, 1}, {1, 1},
        {-2, 0}, {2, 0},  {0, -2}, {0, 2},   {-2, -1}, {2, -1},  {-2, 1}, {2, 1},  {-1, -2},
        {1, -2}, {-1, 2}, {1, 2},  {-2, -2}, {2, -2},  {-2, 2},  {2, 2}};
    long c[3];
    cellCoords(p, c);
    const float width = 1.0f / mInv, pad = 0.01f * width;
    const long x0 = std::max(0L, c[0] - kReach), x1 = std::min(mDims[0] - 1, c[0] + kReach);
    for (const auto& o : kRows) {
      if (!mIs3d && o[1] != 0) continue;
      const long y = c[1] + o[0], z = c[2] + o[1];
      if (y < 0 || y >= mDims[1] || z < 0 || z >= mDims[2]) continue;
      // Distance from p to the row's slab in y and z, less a pad for the rounding of the cell
      // assignment (so a particle is never cut, only a few more kept).
      const auto gap = [&](int a, long cell) {
        const float centre = mLo[a] + (static_cast<float>(cell) + 0.5f) * width;
        return std::max(0.0f, std::abs(p[a] - centre) - 0.5f * width - pad);
      };
      const float dy = gap(1, y), dz = mIs3d ? gap(2, z) : 0.0f;
      if (mRadius2 - dy * dy - dz * dz <= 0.0f) continue;
      const long row = (z * mDims[1] + y) * mDims[0];
      if (rows(mStart[row + x0], mStart[row + x1 + 1])) return true;
    }
    return false;
  }

  /// Same, but the cell of `p` first: a particle in a crowd finds a neighbour in a few distance
  /// tests, and an early exit skips the other 124 cells.
  template <class Visit>
  bool scanOwnCellFirst(const Eigen::Vector3f& p, Visit&& visit) const {
    const long cell = cellOf(p);
    if (scanSlots(p, mStart[cell], mStart[cell + 1], visit)) return true;
    return scan(p, visit);
  }

 private:
  void cellCoords(const Eigen::Vector3f& p, long* c) const {
    for (int a = 0; a < 3; ++a)
      c[a] = std::clamp(static_cast<long>((p[a] - mLo[a]) * mInv), 0L, mDims[a] - 1);
    if (!mIs3d) c[2] = 0;
  }
  long cellOf(const Eigen::Vector3f& p) const {
    long c[3];
    cellCoords(p, c);
    return (c[2] * mDims[1] + c[1]) * mDims[0] + c[0];
  }
  template <class Visit>
  bool scanSlots(const Eigen::Vector3f& p, std::uint32_t begin, std::uint32_t end,
                 Visit& visit) const {
    for (std::uint32_t t = begin; t < end; ++t) {
      const float d2 = (mSorted[t] - p).squaredNorm();
      if (d2 < mRadius2 && visit(t, d2)) return true;
    }
    return false;
  }

  bool mIs3d;
  float mRadius2;
  Eigen::Vector3f mLo;
  float mInv = 0.0f;
  std::array<long, 3> mDims{};
  std::vector<std::uint32_t> mStart;  ///< first sorted slot of each cell, and the end
  std::vector<std::uint32_t> mOrder;
  std::vector<Eigen::Vector3f> mSorted;
  std::vector<float> mX, mY, mZ;  ///< mSorted by coordinate, padded
};

/// Adds the poly6 terms max(0, 1 - |q - p|^2 / support^2)^3 of the `len` sorted slots from `x`,
/// `y`, `z` to kLanes interleaved partial sums (slot t of the row into lane t % kLanes): the same
/// sums whatever the vector width (AVX2: one register of 8; the baseline: two of 4), and the
/// compiler vectorises it (a single ordered sum does not vectorise). The last, partial block reads
/// the padding or the next row's slots and multiplies them by 0. Every term is >= 0; max(0, a) is
/// a vector max, not a branch (a row's ends lie beyond the support for about half the
/// candidates: a branch there was mispredicted).
[[gnu::always_inline]] inline void addRow(float* __restrict acc, const float* __restrict x,
                                          const float* __restrict y, const float* __restrict z,
                                          std::uint32_t len, float px, float py, float pz,
                                          float invSupport2) {
  static constexpr float kKeep[2 * kLanes] = {1, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0};
  const auto block = [&](const float* bx, const float* by, const float* bz, const float* keep) {
    for (int l = 0; l < static_cast<int>(kLanes); ++l) {
      const float dx = bx[l] - px, dy = by[l] - py, dz = bz[l] - pz;
      const float a = std::max(1.0f - (dx * dx + dy * dy + dz * dz) * invSupport2, 0.0f);
      acc[l] += keep[l] * (a * a * a);
    }
  };
  std::size_t b = 0;
  for (; b + kLanes <= len; b += kLanes)
    block(x + b, y + b, z + b, kKeep);
  if (b < len) block(x + b, y + b, z + b, kKeep + kLanes - (len - b));  // 1 for the slots left
}

/// The lanes of addRow summed pairwise in a fixed order.
[[gnu::always_inline]] inline float laneSum(const float* acc) {
  return ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
}

/// The density sum of the particle in sorted slot `s` (densityPass): its rows in order, nearest
/// first, into one set of lanes (addRow), whose laneSum is the sum. With `stopAt` >= 0 the sum is
/// checked against it after every row and stops once it reaches it (checking every 2 or 4 rows
/// was slower: interior particles went on for more rows). Float addition is monotone and every
/// term is >= 0, so a partial laneSum never exceeds the whole one: `reached` is exactly whether
/// the whole sum reaches `stopAt`, and the tags are exactly those of the densities (the whole
/// sums). One function with its rows inlined, compiled for AVX2 and the baseline.
struct SlotSum {
  float sum;  ///< the whole sum, or the partial one that reached stopAt
  bool reached;
};
SLUICE_VECTOR_CLONES SlotSum slotSum(const CellGrid& grid, std::size_t s, float invSupport2,
                                     float norm, float stopAt) {
  const Eigen::Vector3f p = grid.sorted(s);
  float acc[kLanes] = {};
  const bool stopped =
      grid.forEachRangeNearestFirst(p, [&](std::uint32_t begin, std::uint32_t end) {
        addRow(acc, grid.xs() + begin, grid.ys() + begin, grid.zs() + begin, end - begin, p.x(),
               p.y(), p.z(), invSupport2);
        return stopAt >= 0.0f && laneSum(acc) * norm >= stopAt;
      });
  const float sum = laneSum(acc);
  return {sum, stopped || (stopAt >= 0.0f && sum * norm >= stopAt)};
}

/// Sets mark[t] for every sorted slot t within the grid's radius of the particle in slot `s`
/// (squared distance below radius2(), as scanSlots computes it: Eigen's squaredNorm sums
/// dx^2 + (dy^2 + dz^2)).
/// The ranges are forEachRange's whole cell rows; each runs in blocks of kLanes, the last block's
/// slots past the range ORed with 0 (their bytes rewritten unchanged: `mark` has kLanes of
/// padding and belongs to one thread). One function with its rows inlined, compiled for AVX2 and
/// the baseline. Before, one scalar test and atomic store per candidate over chord-cut rows: 3x
/// the CPU time on the real 1M splash.
SLUICE_VECTOR_CLONES void markSphere(const CellGrid& grid, std::size_t s,
                                     std::uint8_t* __restrict mark) {
  static constexpr std::uint8_t kKeep[2 * kLanes] = {1, 1, 1, 1, 1, 1, 1, 1,
                                                     0, 0, 0, 0, 0, 0, 0, 0};
  const Eigen::Vector3f p = grid.sorted(s);
  const float px = p.x(), py = p.y(), pz = p.z(), r2 = grid.radius2();
  grid.forEachRange(p, [&](std::uint32_t begin, std::uint32_t end) {
    const float *x = grid.xs() + begin, *y = grid.ys() + begin, *z = grid.zs() + begin;
    std::uint8_t* m = mark + begin;
    const std::uint32_t len = end - begin;
    const auto block = [&](std::uint32_t b, const std::uint8_t* keep) {
      for (int l = 0; l < static_cast<int>(kLanes); ++l) {
        const float dx = x[b + l] - px, dy = y[b + l] - py, dz = z[b + l] - pz;
        m[b + l] |= keep[l] & static_cast<std::uint8_t>(dx * dx + (dy * dy + dz * dz) < r2);
      }
    };
    std::uint32_t b = 0;
    for (; b + kLanes <= len; b += kLanes)
      block(b, kKeep);
    if (b < len) block(b, kKeep + kLanes - (len - b));
    return false;
  });
}

/// The kernel density pass: relative densities into `density`, or, when `tags` is given, the tags
/// instead (1 below 1 - threshold). The poly6 sum of each particle (slotSum) runs over the
/// contiguous slot ranges of its cell rows, nearest rows first, in a fixed order: deterministic.
/// The tag pass stops a particle's sum once it reaches the interior bound (an interior particle,
/// most of a fluid), and its tags are exactly those of the densities (see slotSum).
void densityPass(const sim::ParticleFrame& frame, const TaggingParams& params, float* density,
                 std::uint8_t* tags) {
  const std::size_t n = frame.positions.size();
  const bool is3d = frame.dimension == 3;
  const double support = params.supportRatio * frame.spacing;
  const float norm = static_cast<float>(1.0 / latticeDensity(is3d ? 3 : 2, params.supportRatio));
  const float limit = static_cast<float>(1.0 - params.threshold);
  const float invSupport2 = static_cast<float>(1.0 / (support * support));
  const CellGrid grid(frame.positions, is3d, support, /*coordinates=*/true);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& r) {
    for (std::size_t s = r.begin(); s < r.end(); ++s) {
      const auto [sum, interior] = slotSum(grid, s, invSupport2, norm, tags ? limit : -1.0f);
      if (tags) {
        tags[grid.order(s)] = interior ? 0 : 1;
      } else {
        density[grid.order(s)] = static_cast<float>(sum * norm);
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
  densityPass(frame, params, out.data(), nullptr);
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
  if (auto errors = params.validate(); !errors.empty()) throw InputError(std::move(errors));
  std::vector<std::uint8_t> tags(frame.positions.size(), 0);
  if (tags.empty()) return tags;
  if (!(std::isfinite(frame.spacing) && frame.spacing > 0.0))
    throw InputError("surface tagging: particle spacing must be > 0, got " +
                     formatNumber(frame.spacing));
  densityPass(frame, params, nullptr, tags.data());
  return tags;
}

void tagFrame(sim::ParticleFrame& frame, const TaggingParams& params) {
  frame.surfaceTags = tagSurface(frame, params);
}

}  // namespace sluice::surface

namespace sluice::surface {

std::vector<std::uint8_t> expandTags(const sim::ParticleFrame& frame,
                                     const std::vector<std::uint8_t>& tags, double radius) {
  if (tags.size() != frame.positions.size())
    throw Error("expandTags: " + std::to_string(tags.size()) + " tags for " +
                std::to_string(frame.positions.size()) + " particles");
  std::vector<std::uint8_t> out = tags;
  if (!(radius > 0.0) || std::none_of(tags.begin(), tags.end(), [](auto t) { return t != 0; }))
    return out;
  // Scattered from the tagged particles, a fraction of a fluid (gathering for every particle
  // scanned the deep interior too: CPU s 0.31-0.38 against 0.06-0.07 on the 1M block, 0.65-0.75
  // against 0.18-0.24 on the 786k refined dam break), in vectorised blocks (markSphere). Each
  // thread marks its own copy of the sorted slots (a block rewrites the bytes of its whole
  // width), and the copies are ORed: the result does not depend on which thread marked what.
  const CellGrid grid(frame.positions, frame.dimension == 3, radius, /*coordinates=*/true);
  const std::size_t n = grid.size();
  tbb::enumerable_thread_specific<std::vector<std::uint8_t>> marks(
      [n] { return std::vector<std::uint8_t>(n + kLanes, 0); });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const auto& r) {
    std::uint8_t* mark = marks.local().data();
    for (std::size_t s = r.begin(); s < r.end(); ++s) {
      if (!tags[grid.order(s)]) continue;
      markSphere(grid, s, mark);
    }
  });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1 << 14), [&](const auto& r) {
    for (const auto& mark : marks)
      for (std::size_t s = r.begin(); s < r.end(); ++s)
        if (mark[s]) out[grid.order(s)] = 1;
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
  // Early exit at the first neighbour found, own cell first: a candidate in a crowd costs a few
  // distance tests, only a truly isolated one scans every cell.
  const CellGrid grid(frame.positions, frame.dimension == 3, radius);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, grid.size(), 4096), [&](const auto& r) {
    for (std::size_t s = r.begin(); s < r.end(); ++s) {
      const std::uint32_t i = grid.order(s);
      if (!out[i]) continue;
      if (grid.scanOwnCellFirst(grid.sorted(s),
                                [&](std::uint32_t t, float) { return grid.order(t) != i; }))
        out[i] = 0;
    }
  });
  return out;
}

}  // namespace sluice::surface
