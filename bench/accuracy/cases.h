#pragma once
/// @file
/// The accuracy cases of bench_accuracy and the stress tests (tests/sim/stress_*.cpp): scene
/// geometry, the option sets, and the error measures against the reference data of
/// ../shared/data/ (README there). The bench runs them at several resolutions and writes one CSV
/// per case; the stress tests run small versions with stated tolerances. Keeping one copy of the
/// measurement means the CI numbers and the published table cannot drift apart.
///
/// Measures (docs/validation.md, "Run time against error"):
/// - dam break, Martin & Moyce 1952 (column a wide, 2a high, against the wall x = 0): the surge
///   front is the largest x + dp/2 among fluid particles with y < 2 dp (the toe on the floor,
///   not spray above it); the column height is the largest y + dp/2 among fluid particles with
///   x < dp (the particle column against the wall). Both equal the exact a and 2a at t = 0.
///   Errors are RMS and max of Z - Z_ref (Z = front / a) and H - H_ref (H = height / 2a) over
///   every published time (the run sampled every 5 ms, interpolated linearly), as published
///   and with one time shift for the lag of the experiment's gate (fitTimeShift).
/// - Taylor-Green vortex, Re = 100 (scenes/taylor_green_2d.json,
/// tests/sim/validation_taylor_green.cpp):
///   the relative error of the largest particle speed against U exp(-8 pi^2 t / Re) at t = 1 and
///   2 s, and the RMS of u - u_exact over the particles over the exact largest speed.
/// - Poiseuille flow (Morris et al. 1997, tests/sim/validation_poiseuille.cpp): the L2 (RMS over
///   particle layers) error of the mean layer velocity against the series solution at t = 1 s
///   (steady state: 10 decay times), over u_max, with no-slip at the plates and at the first
///   boundary layer (where dynamic boundary particles hold v = 0).
/// - hydrostatic tank, run for 2 s: settling time = the first sample time from which the largest
///   fluid speed stays below 2 % of sqrt(g H) to the end; the mean pressure over the last 0.2 s
///   in bins of 2 dp over the central half of the tank, from 3 dp above the floor to
///   3 dp below the surface, against rho0 g (H - y), as a fraction of rho0 g H (max and RMS).

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "common/errors.h"
#include "sim/simulation.h"

namespace sluice::accuracy {

using sim::Box;
using sim::ParticleFrame;
using sim::SimParams;
using sim::Simulation;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// The lag of Martin & Moyce's release behind an ideal instantaneous one, in tau = t sqrt(g/a):
/// fitted once (fitTimeShift, `bench_accuracy --case fit_shift`) on the default options at
/// a / dp = 20 over the compared span, and applied unchanged to every run (README of
/// ../shared/data: shift once, not per point).
constexpr double kMartinMoyceLagTau = 0.11;

/// A named option set: a change applied on top of the scene-format defaults (SimParams{}).
struct OptionSet {
  std::string name;
  std::function<void(SimParams&)> apply;
};

/// The scene-format defaults until session 4 (symplectic at CFL 0.2): the base of the
/// one-change-at-a-time sets, so that their rows keep the meaning they were measured with.
inline void sessionThreeDefaults(SimParams& p) {
  p.integrator = sim::Integrator::Symplectic;
  p.cfl = 0.2;
}

/// The option sets compared on every case: the defaults, then one change at a time (kernel,
/// integrator, viscosity, density treatment) from the session-3 defaults (symplectic, CFL 0.2),
/// so each row says what that one choice buys.
inline std::vector<OptionSet> standardOptionSets() {
  using sim::Integrator;
  using sim::KernelType;
  using sim::ViscosityType;
  auto from = [](std::function<void(SimParams&)> change) {
    return [change](SimParams& p) {
      sessionThreeDefaults(p);
      change(p);
    };
  };
  return {
      {"default", [](SimParams&) {}},
      {"wendland", from([](SimParams& p) { p.kernel = KernelType::Wendland; })},
      {"quadratic", from([](SimParams& p) { p.kernel = KernelType::Quadratic; })},
      {"gaussian", from([](SimParams& p) {
         p.kernel = KernelType::Gaussian;
         p.boundaryLayers = 4;  // support 3h = 3.9 dp
       })},
      {"verlet", from([](SimParams& p) { p.integrator = Integrator::Verlet; })},
      {"predictor_corrector",
       from([](SimParams& p) { p.integrator = Integrator::PredictorCorrector; })},
      {"beeman", from([](SimParams& p) { p.integrator = Integrator::Beeman; })},
      {"alpha_0.05", from([](SimParams& p) { p.alpha = 0.05; })},
      {"laminar", from([](SimParams& p) { p.viscosity = ViscosityType::Laminar; })},
      {"delta_0.1", from([](SimParams& p) { p.densityDiffusion = 0.1; })},
  };
}

/// The other candidates for the defaults (docs/validation.md, "The defaults and the Pareto
/// front"), each an integrator, Courant number and density treatment: the session-3 defaults,
/// larger Courant numbers where the integrator's stable range allows them, with and without
/// delta-SPH. (The defaults themselves, Beeman at CFL 0.4, were the candidate beeman_cfl_0.4.)
inline std::vector<OptionSet> candidateOptionSets() {
  using sim::Integrator;
  auto set = [](Integrator integrator, double cfl, double delta) {
    return [=](SimParams& p) {
      p.integrator = integrator;
      p.cfl = cfl;
      p.densityDiffusion = delta;
    };
  };
  return {
      {"symplectic_cfl_0.2", set(Integrator::Symplectic, 0.2, 0.0)},
      {"symplectic_cfl_0.3", set(Integrator::Symplectic, 0.3, 0.0)},
      {"beeman_cfl_0.5", set(Integrator::Beeman, 0.5, 0.0)},
      {"beeman_cfl_0.4_delta_0.1", set(Integrator::Beeman, 0.4, 0.1)},
      {"symplectic_cfl_0.3_delta_0.1", set(Integrator::Symplectic, 0.3, 0.1)},
  };
}

/// Every option set the bench knows: the defaults, the candidates for them, then the other
/// standard sets (the order of the runs: what decides the defaults first).
inline std::vector<OptionSet> allOptionSets() {
  std::vector<OptionSet> standard = standardOptionSets();
  std::vector<OptionSet> all = {standard.front()};
  for (auto& o : candidateOptionSets())
    all.push_back(o);
  for (std::size_t i = 1; i < standard.size(); ++i)
    all.push_back(standard[i]);
  return all;
}

/// Wall and CPU seconds of a piece of work (CPU: the process, which on a shared machine says
/// what the run cost even when it had to wait for a core).
class Timer {
 public:
  Timer() : mWall(std::chrono::steady_clock::now()), mCpu(std::clock()) {}
  double wall() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - mWall).count();
  }
  double cpu() const { return static_cast<double>(std::clock() - mCpu) / CLOCKS_PER_SEC; }

 private:
  std::chrono::steady_clock::time_point mWall;
  std::clock_t mCpu;
};

/// What every run reports besides its errors.
struct RunInfo {
  std::size_t particles = 0;  ///< fluid particles at the start
  std::uint64_t steps = 0;
  double wallSeconds = 0, cpuSeconds = 0;
  std::size_t removed = 0;
  double maxDensityDeviation = 0;
  std::string status = "ok";  ///< "ok", or "blow-up: <message>"
};

inline void finish(RunInfo& info, const Simulation& sim, const Timer& timer) {
  info.steps = sim.stats().steps;
  info.removed = sim.stats().removedParticles;
  info.maxDensityDeviation = sim.stats().maxDensityDeviation;
  info.wallSeconds = timer.wall();
  info.cpuSeconds = timer.cpu();
}

// ------------------------------------------------------------------------------------------------
// Reference data

/// Two columns of a ../shared/data CSV (lines starting with '#' and the header skipped).
struct Series {
  std::vector<double> x, y;
};

inline Series readSeries(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open the reference data");
  Series s;
  std::string line;
  bool header = true;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    if (header) {
      header = false;
      continue;
    }
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream row(line);
    double a = 0, b = 0;
    if (row >> a >> b) {
      s.x.push_back(a);
      s.y.push_back(b);
    }
  }
  if (s.x.empty()) throw InputError(path + ": no data rows");
  return s;
}

// ------------------------------------------------------------------------------------------------
// 2D dam break against Martin & Moyce (1952), column of height 2a (their Tables 2 and 6)

struct DamBreakSetup {
  double a = 0.25;         ///< m, column width (scenes/dam_break_2d.json)
  double resolution = 20;  ///< a / dp
  double tankLength = 10;  ///< in units of a: long enough that the front and the reflected bore
                           ///< never disturb the published times (Z reaches 4.1, tau 7.4)
  /// Compare up to this tau = t sqrt(g/a): every front point (they end at tau = 2.35) and the
  /// height points to 3.44 (13 of 17; the last four, a residual column of a few particle
  /// layers, would double the run time).
  double endTau = 3.5;
  double maxFrontZ = 1e9;  ///< compare front points with Z_ref up to this (short tanks)
  double continueTo = 0;   ///< s: after the comparison, run on to this time (3D: the impact)
};

inline SimParams damBreakParams(const DamBreakSetup& s) {
  SimParams p;
  p.dimension = 2;
  p.spacing = s.a / s.resolution;
  p.container = Box{{0, 0, 0}, {s.tankLength * s.a, 2.4 * s.a, 0}};
  p.fluid = {{Box{{0, 0, 0}, {s.a, 2 * s.a, 0}}, Eigen::Vector3d::Zero()}};
  return p;
}

/// The 3D dam break of scenes/dam_break_3d.json (a = 0.2 m, column 2a high and 1.5a deep, tank
/// 4a long) at spacing a / resolution.
inline SimParams damBreak3dParams(double resolution) {
  SimParams p;
  p.dimension = 3;
  p.spacing = 0.2 / resolution;
  p.container = Box{{0, 0, 0}, {0.8, 0.5, 0.3}};
  p.fluid = {{Box{{0, 0, 0}, {0.2, 0.4, 0.3}}, Eigen::Vector3d::Zero()}};
  return p;
}

/// Surge front (m): the toe on the floor, see the file comment.
inline double surgeFront(const ParticleFrame& f) {
  double front = -std::numeric_limits<double>::infinity();
  for (const auto& x : f.positions) {
    if (x.y() < 2.0 * f.spacing) front = std::max(front, static_cast<double>(x.x()));
  }
  return front + 0.5 * f.spacing;
}

/// Residual column height at the wall x = container.min.x (m): 0 once no particle is left
/// within 1.5 dp of the wall.
inline double columnHeight(const ParticleFrame& f) {
  double top = -std::numeric_limits<double>::infinity();
  for (const auto& x : f.positions) {
    if (x.x() - f.container.min.x() < 1.5 * f.spacing) {
      top = std::max(top, static_cast<double>(x.y()));
    }
  }
  return std::isfinite(top) ? top - f.container.min.y() + 0.5 * f.spacing : 0.0;
}

/// Martin & Moyce's front and height tables for the column of height 2a.
struct MartinMoyce {
  Series front;   ///< T = t sqrt(2g/a), Z = x / a
  Series height;  ///< tau = t sqrt(g/a), H = h / (2a)
  explicit MartinMoyce(const std::string& dataDir)
      : front(readSeries(dataDir + "/martin_moyce_1952_front_n2_2.csv")),
        height(readSeries(dataDir + "/martin_moyce_1952_height_n2_2.csv")) {}
};

struct DamBreakErrors {
  double frontRms = kNaN, frontMax = kNaN;    ///< of Z - Z_ref
  double heightRms = kNaN, heightMax = kNaN;  ///< of H - H_ref
};

struct DamBreakResult {
  RunInfo info;
  double a = 0, g = 0;         ///< m, m/s^2
  double compareUntil = 0;     ///< s, last time sampled for the comparison
  double maxFrontZ = 1e9;      ///< front points with Z_ref above this are not compared
  std::vector<double> t;       ///< s, uniform samples from 0
  std::vector<double> front;   ///< Z = x / a at each sample
  std::vector<double> height;  ///< H = h / (2a) at each sample
  std::size_t finalFluid = 0;  ///< fluid particles in the domain at the end
  DamBreakErrors errors;       ///< against the data as published (no time shift)

  /// Linear interpolation of a sampled curve at time `time` (NaN outside the samples).
  double at(const std::vector<double>& curve, double time) const {
    if (t.size() < 2 || time < t.front() || time > t.back()) return kNaN;
    const double dt = t[1] - t[0];
    const std::size_t i = std::min(t.size() - 2, static_cast<std::size_t>(time / dt));
    const double w = (time - t[i]) / dt;
    return (1 - w) * curve[i] + w * curve[i + 1];
  }

  /// Errors against the data when the experiment lags the ideal release by `shiftTau` (in units
  /// of sqrt(a/g); the gate opening, README of ../shared/data): the run at t - shift is
  /// compared with the measurement at t.
  DamBreakErrors compare(const MartinMoyce& ref, double shiftTau = 0.0) const {
    DamBreakErrors e;
    const double shift = shiftTau * std::sqrt(a / g);
    auto accumulate = [&](const Series& data, double timeScale, const std::vector<double>& curve,
                          bool isFront, double& rms, double& max) {
      double sum = 0;
      int n = 0;
      max = 0;
      for (std::size_t i = 0; i < data.x.size(); ++i) {
        if (isFront && data.y[i] > maxFrontZ) continue;
        const double time = data.x[i] / timeScale;
        if (time > compareUntil + 1e-12) continue;
        const double v = at(curve, time - shift);
        if (std::isnan(v)) continue;
        sum += (v - data.y[i]) * (v - data.y[i]);
        max = std::max(max, std::abs(v - data.y[i]));
        ++n;
      }
      rms = n ? std::sqrt(sum / n) : kNaN;
      if (!n) max = kNaN;
    };
    accumulate(ref.front, std::sqrt(2 * g / a), front, true, e.frontRms, e.frontMax);
    accumulate(ref.height, std::sqrt(g / a), height, false, e.heightRms, e.heightMax);
    return e;
  }
};

/// The one time shift (in tau = t sqrt(g/a)) that best fits the run to the data: least squares
/// of the front and height errors together, over shifts in [0, maxShiftTau] in steps of 0.01.
inline double fitTimeShift(const DamBreakResult& r, const MartinMoyce& ref, double maxShiftTau) {
  double best = 0, bestCost = std::numeric_limits<double>::infinity();
  for (double shift = 0; shift <= maxShiftTau + 1e-12; shift += 0.01) {
    const DamBreakErrors e = r.compare(ref, shift);
    const double cost = e.frontRms * e.frontRms + e.heightRms * e.heightRms;
    if (cost < bestCost) {
      bestCost = cost;
      best = shift;
    }
  }
  return best;
}

/// Runs the dam break, sampling front and height every `sampleEvery` s up to the last published
/// time (or s.endTau), and compares with the data as published. `advanceHook(sim, t)` replaces
/// sim.advanceTo(t) when given (the perturbed-step stress test).
inline DamBreakResult runDamBreak(
    const SimParams& params, const DamBreakSetup& s, const MartinMoyce& ref,
    const std::function<void(Simulation&, double)>& advanceHook = nullptr,
    double sampleEvery = 0.005) {
  DamBreakResult r;
  r.a = s.a;
  r.g = params.gravity.head(2).norm();
  r.maxFrontZ = s.maxFrontZ;
  const double lastFront = ref.front.x.back() / std::sqrt(2 * r.g / s.a);
  const double lastHeight = ref.height.x.back() / std::sqrt(r.g / s.a);
  r.compareUntil = std::min(std::max(lastFront, lastHeight), s.endTau / std::sqrt(r.g / s.a));
  const Timer timer;
  const auto sim = Simulation::create(params);
  r.info.particles = sim->stats().fluidParticles;
  auto advance = [&](double t) {
    if (advanceHook) {
      advanceHook(*sim, t);
    } else {
      sim->advanceTo(t);
    }
  };
  auto sample = [&] {
    const ParticleFrame f = sim->frame();
    r.t.push_back(f.time);
    r.front.push_back(surgeFront(f) / s.a);
    r.height.push_back(columnHeight(f) / (2 * s.a));
  };
  try {
    sample();
    const int samples = static_cast<int>(std::ceil(r.compareUntil / sampleEvery - 1e-9));
    for (int i = 1; i <= samples; ++i) {
      advance(i * sampleEvery);
      sample();
    }
    if (s.continueTo > sim->stats().time) advance(s.continueTo);
    r.errors = r.compare(ref);
  } catch (const NumericalError& e) {
    r.info.status = std::string("blow-up: ") + e.what();
  }
  r.finalFluid = sim->stats().fluidParticles;
  finish(r.info, *sim, timer);
  return r;
}

// ------------------------------------------------------------------------------------------------
// Hydrostatic tank (2D): p = rho0 g (H - y)

struct TankSetup {
  double width = 0.42, depth = 0.3;  ///< m (multiples of the spacings 0.03, 0.015, 0.0075)
  double resolution = 20;            ///< depth / dp
  double endTime = 2.0;              ///< s
  double sampleEvery = 0.02;         ///< s
  double holdFor = 0.2;              ///< s: the pressure is averaged over the last holdFor
};

inline SimParams tankParams(const TankSetup& s) {
  SimParams p;
  p.dimension = 2;
  p.spacing = s.depth / s.resolution;
  p.container = Box{{0, 0, 0}, {s.width, 1.5 * s.depth, 0}};
  p.fluid = {{Box{{0, 0, 0}, {s.width, s.depth, 0}}, Eigen::Vector3d::Zero()}};
  return p;
}

struct PressureProfileError {
  double max = kNaN, rms = kNaN;  ///< fractions of rho0 g H
};

/// Mean pressure in horizontal bins of 2 dp over the central half of the tank, accumulated over
/// any number of frames, against rho0 g (H - y) (file comment). H is the initial water top.
class PressureProfile {
 public:
  PressureProfile(double width, double depth, double spacing)
      : mWidth(width),
        mDepth(depth),
        mDp(spacing),
        mSum(static_cast<std::size_t>(depth / (2 * spacing)), 0.0),
        mCount(mSum.size(), 0) {}
  void add(const ParticleFrame& f) {
    for (std::size_t i = 0; i < f.size(); ++i) {
      const auto& x = f.positions[i];
      if (x.x() < 0.25 * mWidth || x.x() > 0.75 * mWidth) continue;
      const int b = static_cast<int>(std::floor(x.y() / (2 * mDp)));
      if (b < 0 || b >= static_cast<int>(mSum.size())) continue;
      mSum[b] += f.pressures[i];
      mCount[b] += 1;
    }
  }
  void clear() {
    std::fill(mSum.begin(), mSum.end(), 0.0);
    std::fill(mCount.begin(), mCount.end(), 0);
  }
  PressureProfileError error(double rho0, double g) const {
    PressureProfileError e;
    double sq = 0, worst = 0;
    int n = 0;
    for (std::size_t b = 0; b < mSum.size(); ++b) {
      const double y = (b + 0.5) * 2 * mDp;
      if (y < 3 * mDp || y > mDepth - 3 * mDp || mCount[b] == 0) continue;
      const double err =
          std::abs(mSum[b] / mCount[b] - rho0 * g * (mDepth - y)) / (rho0 * g * mDepth);
      worst = std::max(worst, err);
      sq += err * err;
      ++n;
    }
    if (n) {
      e.max = worst;
      e.rms = std::sqrt(sq / n);
    }
    return e;
  }

 private:
  double mWidth, mDepth, mDp;
  std::vector<double> mSum;
  std::vector<long> mCount;
};

inline double maxSpeed(const ParticleFrame& f) {
  double m = 0;
  for (const auto& v : f.velocities)
    m = std::max(m, static_cast<double>(v.norm()));
  return m;
}

struct TankResult {
  RunInfo info;
  PressureProfileError pressure;  ///< averaged over the last holdFor
  double settleTime = kNaN;       ///< s; NaN: not at rest at endTime
  double finalMaxSpeed = kNaN;    ///< m/s
  double simulatedTime = 0;       ///< s
  int crossed = 0;                ///< fluid particles beyond the first boundary layer at the end
};

/// Runs the tank to endTime, sampling every sampleEvery. The tank starts in hydrostatic
/// equilibrium of the continuum, not of the discrete lattice: the particles rearrange, which
/// sets up motion that the viscosity must damp. Settling time: the first sample time from which
/// the largest speed stays below 2 % of sqrt(g H) to the end (NaN: not at rest at the end). The
/// pressure profile is averaged over the last holdFor.
inline TankResult runTank(const SimParams& params, const TankSetup& s) {
  TankResult r;
  const Timer timer;
  const auto sim = Simulation::create(params);
  r.info.particles = sim->stats().fluidParticles;
  const double g = params.gravity.head(2).norm();
  const double threshold = 0.02 * std::sqrt(g * s.depth);
  PressureProfile last(s.width, s.depth, params.spacing);
  try {
    double settledSince = 0;  // t = 0 counts: the start is at rest
    const int samples = static_cast<int>(std::lround(s.endTime / s.sampleEvery));
    const int averageFrom = samples - static_cast<int>(std::lround(s.holdFor / s.sampleEvery));
    for (int i = 1; i <= samples; ++i) {
      sim->advanceTo(i * s.sampleEvery);
      const ParticleFrame f = sim->frame();
      r.finalMaxSpeed = maxSpeed(f);
      if (r.finalMaxSpeed >= threshold) {
        settledSince = kNaN;
      } else if (std::isnan(settledSince)) {
        settledSince = sim->stats().time;
      }
      if (i > averageFrom) last.add(f);
    }
    r.settleTime = settledSince;
    r.pressure = last.error(params.restDensity, g);
    const ParticleFrame f = sim->frame();
    const double tol = 0.5 * f.spacing;
    for (const auto& x : f.positions) {
      if (x.x() < -tol || x.x() > s.width + tol || x.y() < -tol) ++r.crossed;
    }
  } catch (const NumericalError& e) {
    r.info.status = std::string("blow-up: ") + e.what();
  }
  r.simulatedTime = sim->stats().time;
  finish(r.info, *sim, timer);
  return r;
}

// ------------------------------------------------------------------------------------------------
// Long still tank: spurious currents and density drift over many steps

struct StillTankResult {
  RunInfo info;
  double maxKineticRatio = 0;  ///< max over samples of KE / (M g H): spurious currents
  double finalKineticRatio = 0;
  double maxDensityError = 0;  ///< max over samples and particles of |rho/rho0 - 1|
  int crossed = 0;             ///< fluid particles ever seen beyond the first boundary layer
  double simulatedTime = 0;    ///< s
};

inline double kineticEnergy(const ParticleFrame& f) {
  double e = 0;
  for (const auto& v : f.velocities)
    e += 0.5 * f.particleMass * v.squaredNorm();
  return e;
}

/// Steps a settled-start tank `steps` times, sampling every `sampleEvery` steps.
inline StillTankResult runStillTank(const SimParams& params, const TankSetup& s,
                                    std::uint64_t steps, std::uint64_t sampleEvery) {
  StillTankResult r;
  const Timer timer;
  const auto sim = Simulation::create(params);
  r.info.particles = sim->stats().fluidParticles;
  const double g = params.gravity.head(2).norm();
  const double scale =
      params.restDensity * std::pow(params.spacing, 2) * r.info.particles * g * s.depth;
  auto sample = [&] {
    const ParticleFrame f = sim->frame();
    const double ke = kineticEnergy(f) / scale;
    r.maxKineticRatio = std::max(r.maxKineticRatio, ke);
    r.finalKineticRatio = ke;
    const double tol = 0.5 * f.spacing;
    for (std::size_t i = 0; i < f.size(); ++i) {
      const auto& x = f.positions[i];
      if (x.x() < -tol || x.x() > s.width + tol || x.y() < -tol) ++r.crossed;
      r.maxDensityError =
          std::max(r.maxDensityError, std::abs(f.densities[i] / f.restDensity - 1.0));
    }
  };
  try {
    for (std::uint64_t i = 1; i <= steps; ++i) {
      sim->step();
      if (i % sampleEvery == 0) sample();
    }
  } catch (const NumericalError& e) {
    r.info.status = std::string("blow-up: ") + e.what();
  }
  finish(r.info, *sim, timer);
  r.simulatedTime = sim->stats().time;
  return r;
}

// ------------------------------------------------------------------------------------------------
// Violent impact: a column thrown at a wall

struct ImpactSetup {
  double resolution = 20;  ///< column width / dp
  double speed = 5.0;      ///< m/s towards +x
  double endTime = 0.4;    ///< s
  /// An obstacle in the column's path, 0.15 m before the wall: a 5 cm x 8 cm box on the floor
  /// (2D), a vertical cylinder of radius 4 cm and 0.3 m high (3D).
  bool obstacle = false;
};

/// A 0.2 m x 0.2 m column moving at `speed` in a 1 m x 1.5 m tank, 0.4 m from the far wall (the
/// domain reaches 4 tank heights above the top, so a 10 m/s run-up jet of 5 m stays in it); the
/// speed of sound is 10 times the impact speed (Mach 0.1), as an impact scene must set it.
inline SimParams impactParams(const ImpactSetup& s, int dimension = 2) {
  SimParams p;
  p.dimension = dimension;
  p.spacing = 0.2 / s.resolution;
  const double depth = dimension == 3 ? 0.2 : 0.0;
  p.container = Box{{0, 0, 0}, {1.0, 1.5, depth}};
  p.fluid = {{Box{{0.4, 0, 0}, {0.6, 0.2, depth}}, Eigen::Vector3d(s.speed, 0, 0)}};
  p.soundSpeed = 10.0 * std::max(s.speed, std::sqrt(2 * 9.81 * 0.2));
  if (s.obstacle) {
    sim::Obstacle o;
    if (dimension == 2) {
      o.box = Box{{0.8, 0, 0}, {0.85, 0.08, 0}};
    } else {
      o.shape = sim::ObstacleShape::Cylinder;
      o.centre = {0.825, 0.15, 0.1};
      o.radius = 0.04;
      o.length = 0.3;
      o.axis = 1;
    }
    p.obstacles = {o};
  }
  return p;
}

struct ImpactResult {
  RunInfo info;
  int crossed = 0;        ///< fluid particles seen beyond the first boundary layer
  double massChange = 0;  ///< max over samples of |M(t) - M(0)| / M(0), M = fluid in the domain
  long unaccounted = 0;   ///< max over samples of |N(0) - N(t) - removed(t)|: particles lost
                          ///< without being counted (must be 0)
  double maxHeight = 0;   ///< m, highest particle (the run-up jet)
  double maxDensityDeviation = 0;
  int intoObstacle = 0;     ///< fluid particles seen inside an obstacle by more than dp/2
  int obstacleContact = 0;  ///< max over samples of fluid particles within 2 dp of an obstacle
};

inline ImpactResult runImpact(const SimParams& params, const ImpactSetup& s,
                              double sampleEvery = 0.01) {
  ImpactResult r;
  const Timer timer;
  const auto sim = Simulation::create(params);
  const ParticleFrame start = sim->frame();
  r.info.particles = start.size();
  const double mass0 = start.particleMass * static_cast<double>(start.size());
  const Box c = params.container;
  const int dim = params.dimension;
  try {
    const int samples = static_cast<int>(std::lround(s.endTime / sampleEvery));
    for (int i = 1; i <= samples; ++i) {
      sim->advanceTo(i * sampleEvery);
      const ParticleFrame f = sim->frame();
      const double tol = 0.5 * f.spacing;
      for (const auto& x : f.positions) {
        bool through = x.y() < c.min.y() - tol;
        for (int d = 0; d < dim; ++d) {
          if (d == 1) continue;
          // A wall is crossed only below its top: above it the jet may spill over.
          if ((x[d] < c.min[d] - tol || x[d] > c.max[d] + tol) && x.y() < c.max.y()) through = true;
        }
        if (through) ++r.crossed;
        r.maxHeight = std::max(r.maxHeight, static_cast<double>(x.y()));
      }
      int contact = 0;
      for (const sim::Obstacle& ob : params.obstacles) {
        for (const auto& xf : f.positions) {
          const double sd = ob.signedDistance(xf.cast<double>(), dim);
          if (sd < -tol) ++r.intoObstacle;
          if (sd < 2.0 * f.spacing) ++contact;
        }
      }
      r.obstacleContact = std::max(r.obstacleContact, contact);
      // Only the fluid still in the domain counts: a particle lost through a wall (and removed)
      // is mass lost.
      const double mass = f.particleMass * static_cast<double>(f.size());
      r.massChange = std::max(r.massChange, std::abs(mass - mass0) / mass0);
      const long unaccounted = static_cast<long>(start.size()) - static_cast<long>(f.size()) -
                               static_cast<long>(sim->stats().removedParticles);
      r.unaccounted = std::max(r.unaccounted, std::labs(unaccounted));
    }
  } catch (const NumericalError& e) {
    r.info.status = std::string("blow-up: ") + e.what();
  }
  finish(r.info, *sim, timer);
  r.maxDensityDeviation = r.info.maxDensityDeviation;
  return r;
}

// ------------------------------------------------------------------------------------------------
// Taylor-Green vortex, Re = 100 (2D, periodic): the case of scenes/taylor_green_2d.json

/// The scene's vortex (U = L = 1, nu = 0.01, c0 = 10 U, laminar Lo & Shao, Sun et al. 2017
/// shifting) at `perSide` particles per side. Option sets apply on top of it.
inline SimParams taylorGreenParams(int perSide) {
  SimParams p;
  p.dimension = 2;
  p.gravity = Eigen::Vector3d::Zero();
  p.container = Box{{0, 0, 0}, {1, 1, 0}};
  p.periodic = {true, true, false};
  sim::FluidBlock block;
  block.box = p.container;
  block.taylorGreenSpeed = 1.0;
  p.fluid = {block};
  p.spacing = 1.0 / perSide;
  p.soundSpeed = 10.0;  // Mach 0.1
  p.viscosity = sim::ViscosityType::Laminar;
  p.laminarViscosity = 0.01;  // Re = U L / nu = 100
  p.shifting = sim::ParticleShifting::Sun;
  return p;
}

struct TaylorGreenSample {
  double t = 0;
  double maxSpeed = kNaN;  ///< largest particle speed / U exp(-8 pi^2 t / Re)
  double rms = kNaN;       ///< RMS of |u - u_exact| over the particles / U exp(-8 pi^2 t / Re)
};

struct TaylorGreenResult {
  RunInfo info;
  std::vector<TaylorGreenSample> samples;  ///< one per requested time (NaN after a blow-up)
};

inline TaylorGreenResult runTaylorGreen(const SimParams& params, const std::vector<double>& times) {
  TaylorGreenResult r;
  const Timer timer;
  const auto sim = Simulation::create(params);
  r.info.particles = sim->stats().fluidParticles;
  const double k = 2.0 * std::numbers::pi, nu = params.laminarViscosity;
  try {
    for (double t : times) {
      sim->advanceTo(t);
      const ParticleFrame f = sim->frame();
      const double decay = std::exp(-2.0 * nu * k * k * t);
      double top = 0, err2 = 0;
      for (std::size_t i = 0; i < f.size(); ++i) {
        const double x = f.positions[i].x(), y = f.positions[i].y();
        const double ue = -decay * std::cos(k * x) * std::sin(k * y);
        const double ve = decay * std::sin(k * x) * std::cos(k * y);
        const double u = f.velocities[i].x(), v = f.velocities[i].y();
        top = std::max(top, std::hypot(u, v));
        err2 += (u - ue) * (u - ue) + (v - ve) * (v - ve);
      }
      TaylorGreenSample s;
      s.t = t;
      s.maxSpeed = top / decay;
      s.rms = std::sqrt(err2 / static_cast<double>(f.size())) / decay;
      r.samples.push_back(s);
    }
  } catch (const NumericalError& e) {
    r.info.status = std::string("blow-up: ") + e.what();
  }
  while (r.samples.size() < times.size()) {
    TaylorGreenSample s;
    s.t = times[r.samples.size()];
    r.samples.push_back(s);
  }
  finish(r.info, *sim, timer);
  return r;
}

// ------------------------------------------------------------------------------------------------
// Poiseuille flow (Morris, Fox & Zhu 1997): the case of tests/sim/validation_poiseuille.cpp

struct PoiseuilleSetup {
  int layers = 40;       ///< particle layers across the channel
  double width = 1e-3;   ///< m, L
  double nu = 1e-6;      ///< m^2/s
  double force = 2e-4;   ///< m/s^2, body force along x
  double endTime = 1.0;  ///< s: 10 decay times L^2 / (pi^2 nu) of the slowest mode
  double uMax() const { return force * width * width / (8.0 * nu); }
};

/// Plates at y = 0 and L (`lid`), periodic in x over 12 spacings, water at rest pushed by a body
/// force, laminar viscosity (Lo & Shao), c0 = 10 u_max (the viscous limit sets the step).
inline SimParams poiseuilleParams(const PoiseuilleSetup& s) {
  SimParams p;
  p.dimension = 2;
  p.gravity = Eigen::Vector3d::Zero();
  p.bodyForce = Eigen::Vector3d(s.force, 0.0, 0.0);
  p.spacing = s.width / s.layers;
  const double period = 12.0 * p.spacing;  // at least 3 kernel supports
  p.container = Box{{0.0, 0.0, 0.0}, {period, s.width, 0.0}};
  p.periodic = {true, false, false};
  p.lid = true;
  p.fluid = {{Box{{0.0, 0.0, 0.0}, {period, s.width, 0.0}}, Eigen::Vector3d::Zero()}};
  p.soundSpeed = 10.0 * s.uMax();
  p.viscosity = sim::ViscosityType::Laminar;
  p.laminarViscosity = s.nu;
  return p;
}

/// The series solution (Morris et al. 1997) for plates at y = 0 and y = width.
inline double poiseuilleSeries(const PoiseuilleSetup& s, double y, double t, double width) {
  const double pi = std::numbers::pi;
  double u = s.force / (2.0 * s.nu) * y * (width - y);
  for (int n = 0; n < 200; ++n) {
    const double m = 2.0 * n + 1.0;
    u -= 4.0 * s.force * width * width / (s.nu * pi * pi * pi * m * m * m) *
         std::sin(m * pi * y / width) * std::exp(-m * m * pi * pi * s.nu * t / (width * width));
  }
  return u;
}

struct PoiseuilleResult {
  RunInfo info;
  double l2Plates = kNaN, maxPlates = kNaN;  ///< no-slip at the plates, / u_max
  double l2Layer = kNaN, maxLayer = kNaN;    ///< no-slip at the first boundary layer, / u_max
  int crossed = 0;                           ///< fluid particles past a plate's first layer
};

inline PoiseuilleResult runPoiseuille(const SimParams& params, const PoiseuilleSetup& s) {
  PoiseuilleResult r;
  const Timer timer;
  const auto sim = Simulation::create(params);
  r.info.particles = sim->stats().fluidParticles;
  const double dp = params.spacing;
  try {
    sim->advanceTo(s.endTime);
    const ParticleFrame f = sim->frame();
    std::map<long, std::pair<double, double>> sum;  // layer -> (sum u, sum y)
    std::map<long, int> count;
    for (std::size_t i = 0; i < f.size(); ++i) {
      const double y = f.positions[i].y();
      if (y < -0.5 * dp || y > s.width + 0.5 * dp) ++r.crossed;
      const long layer = std::lround(y / dp - 0.5);
      sum[layer].first += f.velocities[i].x();
      sum[layer].second += y;
      count[layer] += 1;
    }
    auto errors = [&](double offset, double& l2, double& worst) {
      double sq = 0;
      worst = 0;
      for (const auto& [layer, su] : sum) {
        const double u = su.first / count[layer], y = su.second / count[layer];
        const double exact = poiseuilleSeries(s, y + offset, f.time, s.width + 2.0 * offset);
        const double e = std::abs(u - exact) / s.uMax();
        sq += e * e;
        worst = std::max(worst, e);
      }
      l2 = std::sqrt(sq / static_cast<double>(sum.size()));
    };
    errors(0.0, r.l2Plates, r.maxPlates);
    errors(0.5 * dp, r.l2Layer, r.maxLayer);
  } catch (const NumericalError& e) {
    r.info.status = std::string("blow-up: ") + e.what();
  }
  finish(r.info, *sim, timer);
  return r;
}

}  // namespace sluice::accuracy
