#include "sim/probes.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "common/errors.h"
#include "sim/kernels.h"

namespace sluice::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

template <int Dim>
std::function<double(double)> kernelFunction(KernelType type, double h, double* support) {
  switch (type) {
    case KernelType::CubicSpline: {
      const CubicSplineKernel<Dim> k(h);
      *support = k.supportRadius();
      return [k](double r) { return k.value(r); };
    }
    case KernelType::Wendland: {
      const WendlandC2Kernel<Dim> k(h);
      *support = k.supportRadius();
      return [k](double r) { return k.value(r); };
    }
    case KernelType::Gaussian: {
      const GaussianKernel<Dim> k(h);
      *support = k.supportRadius();
      return [k](double r) { return k.value(r); };
    }
    case KernelType::Quadratic: {
      const QuadraticKernel<Dim> k(h);
      *support = k.supportRadius();
      return [k](double r) { return k.value(r); };
    }
  }
  throw Error("probes: unknown kernel");
}

}  // namespace

FrameSampler::FrameSampler(const ParticleFrame& frame, KernelType kernel) : mFrame(frame) {
  if (!(frame.smoothingLength > 0.0) || !(frame.particleMass > 0.0))
    throw Error("probes: the frame has no smoothing length or particle mass");
  const int dim = frame.dimension;
  mW = dim == 2 ? kernelFunction<2>(kernel, frame.smoothingLength, &mSupport)
                : kernelFunction<3>(kernel, frame.smoothingLength, &mSupport);
  // Cells of one support radius over the particles' bounding box.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const auto& x : frame.positions) {
    lo = lo.cwiseMin(x.cast<double>());
    hi = hi.cwiseMax(x.cast<double>());
  }
  if (frame.positions.empty()) lo = hi = Eigen::Vector3d::Zero();
  mLower = lo;
  for (int d = 0; d < 3; ++d) {
    mCells[d] = d < dim ? static_cast<int>(std::floor((hi[d] - lo[d]) / mSupport)) + 1 : 1;
  }
  const std::size_t cells = static_cast<std::size_t>(mCells[0]) * mCells[1] * mCells[2];
  std::vector<std::uint32_t> key(frame.size());
  auto cellOf = [&](const Eigen::Vector3f& x) {
    std::size_t c[3] = {0, 0, 0};
    for (int d = 0; d < dim; ++d) {
      const int i = static_cast<int>(std::floor((x[d] - mLower[d]) / mSupport));
      c[d] = static_cast<std::size_t>(std::clamp(i, 0, mCells[d] - 1));
    }
    return static_cast<std::uint32_t>(c[0] + mCells[0] * (c[1] + mCells[1] * c[2]));
  };
  mCellStart.assign(cells + 1, 0);
  for (std::size_t i = 0; i < frame.size(); ++i) {
    key[i] = cellOf(frame.positions[i]);
    ++mCellStart[key[i] + 1];
  }
  for (std::size_t c = 0; c < cells; ++c)
    mCellStart[c + 1] += mCellStart[c];
  mOrder.resize(frame.size());
  std::vector<std::uint32_t> fill(mCellStart.begin(), mCellStart.end() - 1);
  for (std::size_t i = 0; i < frame.size(); ++i)
    mOrder[fill[key[i]]++] = static_cast<std::uint32_t>(i);
}

template <class F>
void FrameSampler::forNeighbours(const Eigen::Vector3d& x, F&& f) const {
  const int dim = mFrame.dimension;
  int lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  for (int d = 0; d < dim; ++d) {
    const double u = (x[d] - mLower[d]) / mSupport;
    // Cells overlapping [x - support, x + support]; none when x is farther from the box.
    lo[d] = std::max(0, static_cast<int>(std::floor(u - 1.0)));
    hi[d] = std::min(mCells[d] - 1, static_cast<int>(std::floor(u + 1.0)));
    if (lo[d] > hi[d]) return;
  }
  const double support2 = mSupport * mSupport;
  for (int k = lo[2]; k <= hi[2]; ++k) {
    for (int j = lo[1]; j <= hi[1]; ++j) {
      const std::size_t row = static_cast<std::size_t>(mCells[0]) * (j + mCells[1] * k);
      for (std::uint32_t n = mCellStart[row + lo[0]]; n < mCellStart[row + hi[0] + 1]; ++n) {
        const std::uint32_t b = mOrder[n];
        const double r2 = (mFrame.positions[b].cast<double>() - x).head(dim).squaredNorm();
        if (r2 < support2) f(b, std::sqrt(r2));
      }
    }
  }
}

double FrameSampler::massDensity(const Eigen::Vector3d& x) const {
  double sum = 0.0;
  forNeighbours(x, [&](std::uint32_t, double r) { sum += mW(r); });
  return sum * mFrame.particleMass;
}

FrameSampler::PointValue FrameSampler::interpolate(const Eigen::Vector3d& x) const {
  double shepard = 0.0, pressure = 0.0;
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();
  const bool haveDensity = mFrame.densities.size() == mFrame.size();
  const bool havePressure = mFrame.pressures.size() == mFrame.size();
  forNeighbours(x, [&](std::uint32_t b, double r) {
    const double rho = haveDensity ? mFrame.densities[b] : mFrame.restDensity;
    const double w = mFrame.particleMass / rho * mW(r);
    shepard += w;
    velocity += w * mFrame.velocities[b].cast<double>();
    pressure += w * (havePressure ? mFrame.pressures[b] : kNaN);
  });
  PointValue out;
  out.shepard = shepard;
  if (shepard > 0.0) {
    out.velocity = velocity / shepard;
    if (mFrame.dimension == 2) out.velocity.z() = 0.0;
    out.pressure = pressure / shepard;
  }
  return out;
}

double FrameSampler::gaugeElevation(double x, double z, double step) const {
  const double floor = mFrame.container.min.y();
  if (!(step > 0.0)) step = 0.25 * mFrame.spacing;
  const double half = 0.5 * mFrame.restDensity;
  // Above the highest particle plus one support the sum is zero: the scan stops there.
  double top = floor;
  for (const auto& p : mFrame.positions)
    top = std::max(top, static_cast<double>(p.y()));
  top += mSupport + step;
  Eigen::Vector3d q(x, floor, mFrame.dimension == 3 ? z : 0.0);
  bool wet = false;
  double previous = massDensity(q);
  wet = previous >= half;
  for (double y = floor + step; y <= top; y += step) {
    q.y() = y;
    const double m = massDensity(q);
    if (wet && m < half) {
      // Linear between (y - step, previous) and (y, m).
      return y - step + step * (previous - half) / (previous - m);
    }
    wet = wet || m >= half;
    previous = m;
  }
  return floor;
}

double surgeFront(const ParticleFrame& frame, int axis, int direction, double band) {
  const double floor = frame.container.min.y();
  double best = -std::numeric_limits<double>::infinity();
  for (const auto& x : frame.positions) {
    if (band > 0.0 && !(x.y() - floor < band)) continue;
    best = std::max(best, direction * static_cast<double>(x[axis]));
  }
  if (!std::isfinite(best)) return kNaN;
  return direction * (best + 0.5 * frame.spacing);
}

HighestPoint highestPoint(const ParticleFrame& frame) {
  HighestPoint out;
  double best = -std::numeric_limits<double>::infinity();
  for (const auto& x : frame.positions) {
    if (x.y() > best) {
      best = x.y();
      out.position = x.cast<double>();
    }
  }
  if (std::isfinite(best)) out.top = best + 0.5 * frame.spacing;
  return out;
}

std::vector<std::string> probeColumns(const ProbeDef& def, int dimension) {
  switch (def.kind) {
    case ProbeKind::Gauge:
      return {"time", "elevation"};
    case ProbeKind::Point:
      if (dimension == 2) return {"time", "vx", "vy", "p", "shepard"};
      return {"time", "vx", "vy", "vz", "p", "shepard"};
    case ProbeKind::Force:
      if (dimension == 2) return {"time", "fx", "fy"};
      return {"time", "fx", "fy", "fz"};
    case ProbeKind::Front:
      return {"time", "front"};
    case ProbeKind::Highest:
      if (dimension == 2) return {"time", "top", "x", "y"};
      return {"time", "top", "x", "y", "z"};
  }
  return {"time"};
}

ProbeRecorder::ProbeRecorder(std::vector<ProbeDef> probes, int dimension, KernelType kernel,
                             double endTime)
    : mDimension(dimension), mKernel(kernel) {
  for (auto& def : probes) {
    if (!(def.rate > 0.0) || !std::isfinite(def.rate))
      throw InputError("probe '" + def.name + "': rate must be > 0");
    ProbeSeries s;
    s.columns = probeColumns(def, dimension);
    s.def = std::move(def);
    // The last k with k / rate <= end, forgiving round-off (end * rate = 100.0000001).
    const double last = std::floor(endTime * s.def.rate + 1e-9);
    mLast.push_back(static_cast<std::uint64_t>(std::max(0.0, last)));
    mNext.push_back(0);
    mSeries.push_back(std::move(s));
  }
}

bool ProbeRecorder::needsBoundaryForces() const {
  return std::any_of(mSeries.begin(), mSeries.end(),
                     [](const ProbeSeries& s) { return s.def.kind == ProbeKind::Force; });
}

double ProbeRecorder::sampleTime(std::size_t probe) const {
  return static_cast<double>(mNext[probe]) / mSeries[probe].def.rate;
}

double ProbeRecorder::nextSampleTime() const {
  double t = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < mSeries.size(); ++i) {
    if (mNext[i] <= mLast[i]) t = std::min(t, sampleTime(i));
  }
  return t;
}

std::size_t ProbeRecorder::sampleDue(const Simulation& simulation) {
  const double now = simulation.stats().time;
  std::vector<std::size_t> due;
  for (std::size_t i = 0; i < mSeries.size(); ++i) {
    // A sample is due when the simulation reached its time (to round-off of one period).
    if (mNext[i] <= mLast[i] && sampleTime(i) <= now + 1e-9 / mSeries[i].def.rate) due.push_back(i);
  }
  if (due.empty()) return 0;
  bool needFrame = false, needSampler = false;
  for (std::size_t i : due) {
    const ProbeKind k = mSeries[i].def.kind;
    needFrame = needFrame || k != ProbeKind::Force;
    needSampler = needSampler || k == ProbeKind::Gauge || k == ProbeKind::Point;
  }
  ParticleFrame frame;
  if (needFrame) frame = simulation.frame();
  frame.time = now;
  std::optional<FrameSampler> sampler;
  if (needSampler) sampler.emplace(frame, mKernel);
  for (std::size_t i : due) {
    sampleOne(i, frame, sampler ? &*sampler : nullptr, &simulation, now);
    // Every period passed is done (the run loop stops at each one, so normally just this one).
    while (mNext[i] <= mLast[i] && sampleTime(i) <= now + 1e-9 / mSeries[i].def.rate)
      ++mNext[i];
  }
  return due.size();
}

std::size_t ProbeRecorder::resume(double time, std::vector<std::vector<std::vector<double>>> rows) {
  if (rows.size() != mSeries.size())
    throw InputError("probes: " + std::to_string(rows.size()) + " series to resume for " +
                     std::to_string(mSeries.size()) + " probes");
  std::size_t missing = 0;
  mSamples = 0;
  for (std::size_t i = 0; i < mSeries.size(); ++i) {
    const double rate = mSeries[i].def.rate;
    const double eps = 1e-9 / rate;
    auto& kept = rows[i];
    kept.erase(std::remove_if(kept.begin(), kept.end(),
                              [&](const std::vector<double>& r) {
                                return r.empty() || !(r[0] <= time + eps);
                              }),
               kept.end());
    // Samples scheduled up to `time`: k = 0 .. floor(time * rate).
    const auto due = static_cast<std::uint64_t>(std::floor(time * rate + 1e-9)) + 1;
    const std::uint64_t have = kept.size();
    missing += due > have ? static_cast<std::size_t>(due - have) : 0;
    mNext[i] = 0;
    if (!kept.empty()) {
      // The first scheduled time after the last row kept.
      mNext[i] = static_cast<std::uint64_t>(std::floor(kept.back()[0] * rate + 1e-9)) + 1;
    }
    if (mNext[i] < due) mNext[i] = due;  // what was not written cannot be taken any more
    mSeries[i].rows = std::move(kept);
    mSamples += mSeries[i].rows.size();
  }
  return missing;
}

void ProbeRecorder::sampleAll(const ParticleFrame& frame, const Simulation* simulation) {
  const FrameSampler sampler(frame, mKernel);
  for (std::size_t i = 0; i < mSeries.size(); ++i)
    sampleOne(i, frame, &sampler, simulation, frame.time);
}

void ProbeRecorder::sampleOne(std::size_t probe, const ParticleFrame& frame,
                              const FrameSampler* sampler, const Simulation* simulation,
                              double time) {
  ProbeSeries& s = mSeries[probe];
  const ProbeDef& def = s.def;
  std::vector<double> row{time};
  switch (def.kind) {
    case ProbeKind::Gauge:
      row.push_back(sampler->gaugeElevation(def.position.x(), def.position.z(), def.step));
      break;
    case ProbeKind::Point: {
      const auto v = sampler->interpolate(def.position);
      for (int d = 0; d < mDimension; ++d)
        row.push_back(v.velocity[d]);
      row.push_back(v.pressure);
      row.push_back(v.shepard);
      break;
    }
    case ProbeKind::Force: {
      if (!simulation) throw Error("probe '" + def.name + "': a force probe needs the simulation");
      const BoundaryForce f = simulation->boundaryForce(def.region);
      if (s.rows.empty()) s.boundaryParticles = f.particles;
      for (int d = 0; d < mDimension; ++d)
        row.push_back(f.force[d]);
      break;
    }
    case ProbeKind::Front:
      row.push_back(surgeFront(frame, def.axis, def.direction, def.band));
      break;
    case ProbeKind::Highest: {
      const HighestPoint h = highestPoint(frame);
      row.push_back(h.top);
      for (int d = 0; d < mDimension; ++d)
        row.push_back(h.position[d]);
      break;
    }
  }
  s.rows.push_back(std::move(row));
  ++mSamples;
}

}  // namespace sluice::sim
