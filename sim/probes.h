#pragma once
/// @file
/// Probes: measurements of the fluid sampled as time series (docs/probes.md), the
/// post-processing of SPHysics / DualSPHysics (gauges, point probes, wall forces, surge front).
///
/// - FrameSampler: kernel sums over one ParticleFrame (free-surface gauges, Shepard-normalised
///   point values), with a cell grid built once per frame.
/// - surgeFront(), highestPoint(): extreme positions of the fluid.
/// - ProbeRecorder: a set of probe definitions, each with its own sample rate; tells the run
///   loop when the next sample is due and records the samples. Writing files is app/'s job.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "sim/frame.h"
#include "sim/params.h"
#include "sim/simulation.h"

namespace sluice::sim {

enum class ProbeKind {
  Gauge,    ///< free-surface elevation along a vertical line
  Point,    ///< velocity and pressure at a point
  Force,    ///< force of the fluid on the boundary particles inside a box
  Front,    ///< surge-front position along an axis
  Highest,  ///< the highest point of the fluid
};

/// One probe as the scene declares it. Positions in m, times in s.
struct ProbeDef {
  ProbeKind kind = ProbeKind::Point;
  std::string name;    ///< names the CSV file: DIR/probes/<name>.csv
  double rate = 30.0;  ///< samples per simulated second, 1/s (first sample at t = 0)
  /// Gauge: the vertical line through (x, z) (2D: x; z ignored). Point: the point.
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  /// Gauge: vertical sampling step, m; 0: a quarter of the particle spacing.
  double step = 0.0;
  /// Force: the boundary particles inside this box (m) are summed.
  Box region;
  /// Front: axis 0, 1, 2 (x, y, z) and direction +1 or -1 along it.
  int axis = 0;
  int direction = 1;
  /// Front: only particles less than this height above the container floor count (the toe of
  /// the surge, not spray above it), m; 0: every particle.
  double band = 0.0;
};

/// Kernel sums over the fluid particles of one frame, with the solver's kernel (support radius
/// = kernel ratio * frame.smoothingLength).
class FrameSampler {
 public:
  FrameSampler(const ParticleFrame& frame, KernelType kernel);

  /// Kernel-summed mass sum_b m_b W(x - x_b), kg/m^3 (2D: kg/m^3 per unit depth; it equals the
  /// rest density inside a lattice of fluid at rest).
  double massDensity(const Eigen::Vector3d& x) const;

  struct PointValue {
    Eigen::Vector3d velocity = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    double pressure = std::numeric_limits<double>::quiet_NaN();  ///< Pa
    /// Shepard sum sum_b (m_b / rho_b) W: 1 inside the fluid, about 0.5 at the free surface,
    /// 0 in air (then velocity and pressure are NaN).
    double shepard = 0.0;
  };
  /// Shepard-normalised kernel interpolation: f(x) = sum_b f_b V_b W_b / sum_b V_b W_b with
  /// V_b = m_b / rho_b (Shepard 1968; the normalisation used by SPHysics' probes).
  PointValue interpolate(const Eigen::Vector3d& x) const;

  /// Free-surface elevation on the vertical line through (x, z): scanning upward from the
  /// container floor in steps of `step`, the first height where the kernel-summed mass drops
  /// below half its reference (the rest density) after having been above it; linear
  /// interpolation between the two samples around the crossing. The floor height when the line
  /// is dry. (The scan starts below half at the floor too, where no fluid lies beneath.)
  double gaugeElevation(double x, double z, double step) const;

  const ParticleFrame& frame() const { return mFrame; }

 private:
  template <class F>
  void forNeighbours(const Eigen::Vector3d& x, F&& f) const;

  const ParticleFrame& mFrame;
  std::function<double(double)> mW;  ///< W(r), 1/m^Dim
  double mSupport = 0.0;
  Eigen::Vector3d mLower = Eigen::Vector3d::Zero();
  std::array<int, 3> mCells{1, 1, 1};
  std::vector<std::uint32_t> mCellStart, mOrder;
};

/// The outermost fluid particle along `axis` in `direction` (+1 or -1), plus half a spacing (the
/// edge of its volume): the surge front. Only particles below `band` above the container floor
/// count when band > 0. NaN when no particle counts.
double surgeFront(const ParticleFrame& frame, int axis, int direction, double band);

/// The highest fluid particle: its position, and its top (y + spacing / 2).
struct HighestPoint {
  Eigen::Vector3d position = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  double top = std::numeric_limits<double>::quiet_NaN();  ///< m
};
HighestPoint highestPoint(const ParticleFrame& frame);

/// CSV column names of a probe's samples (the first is "time"), docs/probes.md.
std::vector<std::string> probeColumns(const ProbeDef& def, int dimension);

/// The samples of one probe: one row per sample, values in probeColumns() order.
struct ProbeSeries {
  ProbeDef def;
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  std::size_t boundaryParticles = 0;  ///< Force: particles in the region (at the first sample)
};

/// A set of probes, each sampled at k / rate for k = 0, 1, ... up to the end time.
class ProbeRecorder {
 public:
  ProbeRecorder(std::vector<ProbeDef> probes, int dimension, KernelType kernel, double endTime);

  /// True when a force probe needs SimParams::boundaryForces.
  bool needsBoundaryForces() const;

  /// The earliest sample time not yet taken, s; infinity when every sample is taken.
  double nextSampleTime() const;

  /// Takes every sample due at the simulation's current time (within 1e-9 of a sample period),
  /// from one frame snapshot. Returns the number of samples taken.
  std::size_t sampleDue(const Simulation& simulation);

  /// Samples every probe now from a given frame (and the simulation for forces, may be null
  /// when no force probe is declared), regardless of the schedule.
  void sampleAll(const ParticleFrame& frame, const Simulation* simulation);

  /// Continues series recorded by an earlier, interrupted run that resumes at `time`: probe i
  /// gets rows[i] (CSV rows, time first) up to `time` (later ones are dropped: the resumed run
  /// takes them again), and its schedule continues after the last row kept. Returns the number
  /// of scheduled samples up to `time` that the rows lack (they were not written before the
  /// interruption and cannot be taken again). Throws InputError when the counts differ.
  std::size_t resume(double time, std::vector<std::vector<std::vector<double>>> rows);

  const std::vector<ProbeSeries>& series() const { return mSeries; }
  std::size_t sampleCount() const { return mSamples; }

 private:
  double sampleTime(std::size_t probe) const;
  void sampleOne(std::size_t probe, const ParticleFrame& frame, const FrameSampler* sampler,
                 const Simulation* simulation, double time);

  std::vector<ProbeSeries> mSeries;
  std::vector<std::uint64_t> mNext;  ///< per probe: index k of the next sample
  std::vector<std::uint64_t> mLast;  ///< per probe: last k with k / rate <= end
  int mDimension;
  KernelType mKernel;
  std::size_t mSamples = 0;
};

}  // namespace sluice::sim
