// Run time against error (issue 6): each validation case at several resolutions and option sets,
// and the full versions of the stress tests. One CSV per case into --out; plots and the tables of
// docs/validation.md come from bench/accuracy/plot_accuracy.py. The measures are in
// bench/accuracy/cases.h (shared with tests/sim/stress_*.cpp).
//
//   bench_accuracy [--case NAME]... [--options NAME]... [--quick] [--threads N]
//                  [--out DIR] [--data DIR]
//
// Cases: dam_break_2d, hydrostatic_2d, taylor_green_2d, poiseuille_2d, dam_break_3d (accuracy);
// cfl_sweep, still_tank_cfl, still_tank, impact, perturbed (stress). Default: all; fit_shift (the
// lag of Martin & Moyce's data, fitted once) only on request. Runs use one thread (--threads), so
// that cpu_s is the cost of the run whatever else the machine does; wall_s is reported beside it.
// bench/accuracy/run.sh runs everything at low priority and makes the plots.
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "bench/accuracy/cases.h"

namespace {

using namespace sluice::accuracy;
using sluice::sim::Integrator;

struct Config {
  bool quick = false;
  int threads = 1;
  std::string out = "bench/accuracy/results";
  std::string data = "../shared/data";
  std::set<std::string> cases, options;
};

/// One CSV file, written row by row (flushed, so a long bench shows progress and a killed bench
/// keeps its rows), each row echoed to stdout.
class Csv {
 public:
  Csv(const Config& c, const std::string& name, const std::string& header)
      : mOut(c.out + "/" + name + ".csv") {
    if (!mOut) throw sluice::InputError(c.out + "/" + name + ".csv: cannot write");
    mOut << header << "\n";
    std::printf("== %s\n%s\n", name.c_str(), header.c_str());
  }
  void row(const std::string& line) {
    mOut << line << "\n";
    mOut.flush();
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
  }

 private:
  std::ofstream mOut;
};

std::string num(double v) {
  if (std::isnan(v)) return "nan";
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

/// Status without commas or newlines, so the CSV stays one field per column.
std::string field(std::string s) {
  for (char& c : s) {
    if (c == ',' || c == '\n' || c == '"') c = ';';
  }
  return s.size() > 160 ? s.substr(0, 160) : s;
}

std::string runColumns(const RunInfo& i) {
  return std::to_string(i.particles) + "," + std::to_string(i.steps) + "," + num(i.wallSeconds) +
         "," + num(i.cpuSeconds);
}

std::vector<OptionSet> selected(const Config& c, std::vector<OptionSet> all = allOptionSets()) {
  std::vector<OptionSet> out;
  for (auto& o : all) {
    if (c.options.empty() || c.options.count(o.name)) out.push_back(o);
  }
  return out;
}

bool isCandidate(const std::string& name) {
  for (const auto& o : candidateOptionSets()) {
    if (o.name == name) return true;
  }
  return false;
}

/// Option sets for the viscous validation flows (Taylor-Green, Poiseuille): their physics fixes
/// the laminar viscosity, so the viscosity sets do not apply; `extra` are the case's own.
std::vector<OptionSet> viscousFlowSets(const std::vector<OptionSet>& extra) {
  std::vector<OptionSet> out;
  for (auto& o : allOptionSets()) {
    if (o.name == "alpha_0.05" || o.name == "laminar") continue;
    out.push_back(o);
  }
  for (auto& e : extra)
    out.push_back(e);
  return out;
}

// ------------------------------------------------------------------------------------------------

/// The finest resolution is run only for the defaults and one alternative per axis (kernel,
/// integrator, density treatment): it costs 8 times the one below.
bool finestFor(const std::string& options) {
  return options == "default" || options == "wendland" || options == "verlet" ||
         options == "delta_0.1" || isCandidate(options);
}

/// Whether `res` is the finest of three or more resolutions and `options` does not run there
/// (finestFor); a run asked for by --options runs at every resolution.
template <class Resolution>
bool skipsFinest(const Config& c, const std::string& options, Resolution res,
                 const std::vector<Resolution>& resolutions) {
  return res == resolutions.back() && resolutions.size() > 2 && c.options.empty() &&
         !finestFor(options);
}

/// Every option set at every resolution against Martin & Moyce, errors with the one time shift
/// kMartinMoyceLagTau and as published.
void damBreak2d(const Config& c) {
  const MartinMoyce ref(c.data);
  const std::vector<double> resolutions =
      c.quick ? std::vector<double>{10, 20} : std::vector<double>{10, 20, 40};
  Csv csv(c, "dam_break_2d",
          "options,resolution,spacing,particles,steps,wall_s,cpu_s,err_front_rms,err_height_rms,"
          "front_max,height_max,time_shift_tau,front_rms_unshifted,height_rms_unshifted,"
          "front_max_unshifted,height_max_unshifted,removed,max_density_dev,status");
  Csv curves(c, "dam_break_2d_curves", "options,resolution,t_s,tau,Z,H");
  for (const auto& o : selected(c)) {
    for (double res : resolutions) {
      if (skipsFinest(c, o.name, res, resolutions)) continue;
      DamBreakSetup s;
      s.resolution = res;
      SimParams p = damBreakParams(s);
      p.threads = c.threads;
      o.apply(p);
      const DamBreakResult r = runDamBreak(p, s, ref);
      const DamBreakErrors e = r.compare(ref, kMartinMoyceLagTau), u = r.errors;
      csv.row(o.name + "," + num(res) + "," + num(p.spacing) + "," + runColumns(r.info) + "," +
              num(e.frontRms) + "," + num(e.heightRms) + "," + num(e.frontMax) + "," +
              num(e.heightMax) + "," + num(kMartinMoyceLagTau) + "," + num(u.frontRms) + "," +
              num(u.heightRms) + "," + num(u.frontMax) + "," + num(u.heightMax) + "," +
              std::to_string(r.info.removed) + "," + num(r.info.maxDensityDeviation) + "," +
              field(r.info.status));
      if (o.name != "default" && o.name != "symplectic_cfl_0.2") continue;
      for (std::size_t i = 0; i < r.t.size(); i += 2) {
        curves.row(o.name + "," + num(res) + "," + num(r.t[i]) + "," +
                   num(r.t[i] * std::sqrt(r.g / r.a)) + "," + num(r.front[i]) + "," +
                   num(r.height[i]));
      }
    }
  }
}

/// Fits the experiment's lag once (kMartinMoyceLagTau) on the defaults at a / dp = 20.
void fitShift(const Config& c) {
  const MartinMoyce ref(c.data);
  DamBreakSetup s;
  s.resolution = 20;
  SimParams p = damBreakParams(s);
  p.threads = c.threads;
  const DamBreakResult r = runDamBreak(p, s, ref);
  const double shift = fitTimeShift(r, ref, 1.0);
  const DamBreakErrors e = r.compare(ref, shift);
  std::printf("fitted lag tau = %.2f: front RMS %.4f, height RMS %.4f (unshifted %.4f, %.4f)\n",
              shift, e.frontRms, e.heightRms, r.errors.frontRms, r.errors.heightRms);
}

void hydrostatic2d(const Config& c) {
  Csv csv(c, "hydrostatic_2d",
          "options,resolution,spacing,particles,steps,wall_s,cpu_s,err_pressure_max,"
          "err_pressure_rms,settle_s,simulated_s,final_max_speed,crossed,removed,status");
  const std::vector<double> resolutions =
      c.quick ? std::vector<double>{10, 20} : std::vector<double>{10, 20, 40};
  for (const auto& o : selected(c)) {
    for (double res : resolutions) {
      if (skipsFinest(c, o.name, res, resolutions)) continue;
      TankSetup s;
      s.resolution = res;
      SimParams p = tankParams(s);
      p.threads = c.threads;
      o.apply(p);
      const TankResult r = runTank(p, s);
      csv.row(o.name + "," + num(res) + "," + num(p.spacing) + "," + runColumns(r.info) + "," +
              num(r.pressure.max) + "," + num(r.pressure.rms) + "," + num(r.settleTime) + "," +
              num(r.simulatedTime) + "," + num(r.finalMaxSpeed) + "," + std::to_string(r.crossed) +
              "," + std::to_string(r.info.removed) + "," + field(r.info.status));
    }
  }
}

void damBreak3d(const Config& c) {
  const MartinMoyce ref(c.data);
  Csv csv(c, "dam_break_3d",
          "options,resolution,spacing,particles,steps,wall_s,cpu_s,particle_steps_per_s,"
          "particle_steps_per_cpu_s,err_front_rms,err_front_max,err_height_rms,mass_change,"
          "removed,max_density_dev,status");
  const std::vector<double> resolutions =
      c.quick ? std::vector<double>{6} : std::vector<double>{6, 8, 10};
  std::vector<OptionSet> options;
  for (auto& o : selected(c)) {
    // 3D costs ~30x a 2D run: the defaults and one alternative per axis.
    if (!c.options.empty() || finestFor(o.name)) {
      options.push_back(o);
    }
  }
  for (const auto& o : options) {
    for (double res : resolutions) {
      SimParams p = damBreak3dParams(res);
      p.threads = c.threads;
      o.apply(p);
      DamBreakSetup s;
      s.a = 0.2;
      s.resolution = res;
      s.endTau = 3.0;      // before the bore reflected at x = 4a comes back to the wall
      s.maxFrontZ = 3.7;   // before the front reaches the far wall at Z = 4
      s.continueTo = 1.0;  // through the impact and the run-up
      const DamBreakResult r = runDamBreak(p, s, ref);
      const double work = static_cast<double>(r.info.particles) * r.info.steps;
      const double massChange = r.info.particles == 0
                                    ? kNaN
                                    : std::abs(static_cast<double>(r.finalFluid) -
                                               static_cast<double>(r.info.particles)) /
                                          static_cast<double>(r.info.particles);
      csv.row(o.name + "," + num(res) + "," + num(p.spacing) + "," + runColumns(r.info) + "," +
              num(work / r.info.wallSeconds) + "," + num(work / r.info.cpuSeconds) + "," +
              num(r.errors.frontRms) + "," + num(r.errors.frontMax) + "," +
              num(r.errors.heightRms) + "," + num(massChange) + "," +
              std::to_string(r.info.removed) + "," + num(r.info.maxDensityDeviation) + "," +
              field(r.info.status));
    }
  }
}

/// The Taylor-Green vortex at Re = 100 (scenes/taylor_green_2d.json) at 25, 50 and 100 particles
/// per side, to t = 2 s; the no-shifting and Skillen series show what the shifting buys.
void taylorGreen2d(const Config& c) {
  using sluice::sim::ParticleShifting;
  Csv csv(c, "taylor_green_2d",
          "options,resolution,spacing,particles,steps,wall_s,cpu_s,err_speed_t1,err_speed_t2,"
          "err_rms_t2,speed_ratio_t1,speed_ratio_t2,rms_t1,status");
  const std::vector<OptionSet> extra = {
      {"no_shifting", [](SimParams& p) { p.shifting = ParticleShifting::None; }},
      {"skillen", [](SimParams& p) { p.shifting = ParticleShifting::Skillen; }}};
  const std::vector<int> resolutions =
      c.quick ? std::vector<int>{25} : std::vector<int>{25, 50, 100};
  for (const auto& o : selected(c, viscousFlowSets(extra))) {
    for (int res : resolutions) {
      // 100 per side costs 8 times 50 (4 times the particles, twice the steps): the defaults,
      // the candidates for them and the unshifted vortex (the lattice tears at every resolution).
      if (res == resolutions.back() && resolutions.size() > 2 && c.options.empty() &&
          o.name != "default" && !isCandidate(o.name) && o.name != "no_shifting") {
        continue;
      }
      SimParams p = taylorGreenParams(res);
      p.threads = c.threads;
      o.apply(p);
      const TaylorGreenResult r = runTaylorGreen(p, {1.0, 2.0});
      const auto& s1 = r.samples[0];
      const auto& s2 = r.samples[1];
      csv.row(o.name + "," + std::to_string(res) + "," + num(p.spacing) + "," + runColumns(r.info) +
              "," + num(std::abs(s1.maxSpeed - 1.0)) + "," + num(std::abs(s2.maxSpeed - 1.0)) +
              "," + num(s2.rms) + "," + num(s1.maxSpeed) + "," + num(s2.maxSpeed) + "," +
              num(s1.rms) + "," + field(r.info.status));
    }
  }
}

/// Poiseuille flow (validation_poiseuille) at 10, 20, 40 and 80 layers, steady state at t = 1 s.
void poiseuille2d(const Config& c) {
  using sluice::sim::LaminarForm;
  Csv csv(c, "poiseuille_2d",
          "options,resolution,spacing,particles,steps,wall_s,cpu_s,err_profile_l2,"
          "err_profile_l2_layer,max_plates,max_layer,crossed,removed,status");
  const std::vector<OptionSet> extra = {
      {"morris", [](SimParams& p) { p.laminarForm = LaminarForm::Morris; }},
      {"monaghan", [](SimParams& p) { p.laminarForm = LaminarForm::Monaghan; }}};
  const std::vector<int> resolutions =
      c.quick ? std::vector<int>{10, 20} : std::vector<int>{10, 20, 40, 80};
  for (const auto& o : selected(c, viscousFlowSets(extra))) {
    for (int res : resolutions) {
      if (skipsFinest(c, o.name, res, resolutions)) continue;
      PoiseuilleSetup s;
      s.layers = res;
      SimParams p = poiseuilleParams(s);
      p.threads = c.threads;
      o.apply(p);
      const PoiseuilleResult r = runPoiseuille(p, s);
      csv.row(o.name + "," + std::to_string(res) + "," + num(p.spacing) + "," + runColumns(r.info) +
              "," + num(r.l2Plates) + "," + num(r.l2Layer) + "," + num(r.maxPlates) + "," +
              num(r.maxLayer) + "," + std::to_string(r.crossed) + "," +
              std::to_string(r.info.removed) + "," + field(r.info.status));
    }
  }
}

// ------------------------------------------------------------------------------------------------
// Stress: the full versions of tests/sim/stress_*.cpp

/// Largest stable Courant number per integrator on the dam break of scenes/dam_break_2d.json
/// (1 m tank: the wall impact and the run-up jet are the hard part), a / dp = 20, to t = 1 s.
/// Stable: no NumericalError, no particle through a wall, density deviation below 30 %.
void cflSweep(const Config& c) {
  Csv csv(c, "cfl_sweep",
          "integrator,delta,cfl,particles,steps,wall_s,cpu_s,crossed,removed,max_density_dev,"
          "stable,status");
  struct Scheme {
    std::string name;
    Integrator integrator;
    double delta;  ///< delta-SPH coefficient, 0: off
  };
  // Every integrator, and with delta-SPH the two that the candidate defaults use.
  const std::vector<Scheme> integrators = {
      {"symplectic", Integrator::Symplectic, 0.0},
      {"predictor_corrector", Integrator::PredictorCorrector, 0.0},
      {"verlet", Integrator::Verlet, 0.0},
      {"beeman", Integrator::Beeman, 0.0},
      {"symplectic", Integrator::Symplectic, 0.1},
      {"beeman", Integrator::Beeman, 0.1}};
  const std::vector<double> cfls =
      c.quick ? std::vector<double>{0.2, 0.6}
              : std::vector<double>{0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0};
  for (const auto& [name, integrator, delta] : integrators) {
    if (!c.options.empty() && !c.options.count(name)) continue;
    int unstable = 0;  // ascending: stop after two unstable values in a row
    for (double cfl : cfls) {
      if (unstable >= 2) break;
      DamBreakSetup s;
      s.resolution = 20;
      s.tankLength = 4;
      SimParams p = damBreakParams(s);
      p.threads = c.threads;
      p.container.max.y() = 0.6;
      p.integrator = integrator;
      p.densityDiffusion = delta;
      p.cfl = cfl;
      ImpactSetup is;
      is.endTime = 1.0;
      const ImpactResult r = runImpact(p, is, 0.02);
      const bool stable =
          r.info.status == "ok" && r.crossed == 0 && r.info.maxDensityDeviation < 0.3;
      unstable = stable ? 0 : unstable + 1;
      csv.row(name + "," + num(delta) + "," + num(cfl) + "," + runColumns(r.info) + "," +
              std::to_string(r.crossed) + "," + std::to_string(r.info.removed) + "," +
              num(r.info.maxDensityDeviation) + "," + (stable ? "1" : "0") + "," +
              field(r.info.status));
    }
  }
}

/// The still tank of stillTank at rising Courant numbers, per integrator (with and without
/// delta-SPH): the largest CFL at which 100k steps (--quick: 10k) stay within the still-tank
/// bounds (kinetic energy below 1e-4 M g H, density error below 2 %, nothing escapes). The dam
/// break's sweep finds where a violent flow breaks; this one where a quiet flow starts to move
/// by itself.
void stillTankCfl(const Config& c) {
  Csv csv(c, "still_tank_cfl",
          "integrator,delta,cfl,steps,particles,wall_s,cpu_s,simulated_s,max_kinetic_ratio,"
          "final_kinetic_ratio,max_density_error,crossed,removed,stable,status");
  struct Scheme {
    std::string name;
    Integrator integrator;
    double delta;
  };
  const std::vector<Scheme> schemes = {{"symplectic", Integrator::Symplectic, 0.0},
                                       {"predictor_corrector", Integrator::PredictorCorrector, 0.0},
                                       {"beeman", Integrator::Beeman, 0.0},
                                       {"symplectic", Integrator::Symplectic, 0.1},
                                       {"beeman", Integrator::Beeman, 0.1}};
  const std::uint64_t steps = c.quick ? 10000 : 100000;
  const std::vector<double> cfls =
      c.quick ? std::vector<double>{0.2, 0.6}
              : std::vector<double>{0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0};
  for (const auto& [name, integrator, delta] : schemes) {
    if (!c.options.empty() && !c.options.count(name)) continue;
    int unstable = 0;  // ascending: stop after two unstable values in a row
    for (double cfl : cfls) {
      if (unstable >= 2) break;
      TankSetup s;
      s.resolution = 10;
      SimParams p = tankParams(s);
      p.threads = c.threads;
      p.integrator = integrator;
      p.densityDiffusion = delta;
      p.cfl = cfl;
      const StillTankResult r = runStillTank(p, s, steps, 500);
      const bool stable = r.info.status == "ok" && r.maxKineticRatio < 1e-4 &&
                          r.maxDensityError < 0.02 && r.crossed == 0 && r.info.removed == 0;
      unstable = stable ? 0 : unstable + 1;
      csv.row(name + "," + num(delta) + "," + num(cfl) + "," + std::to_string(r.info.steps) + "," +
              std::to_string(r.info.particles) + "," + num(r.info.wallSeconds) + "," +
              num(r.info.cpuSeconds) + "," + num(r.simulatedTime) + "," + num(r.maxKineticRatio) +
              "," + num(r.finalKineticRatio) + "," + num(r.maxDensityError) + "," +
              std::to_string(r.crossed) + "," + std::to_string(r.info.removed) + "," +
              (stable ? "1" : "0") + "," + field(r.info.status));
    }
  }
}

/// A still tank stepped 100k times (--quick: 10k): spurious currents, density drift, escapes.
void stillTank(const Config& c) {
  Csv csv(c, "still_tank",
          "options,resolution,steps,particles,wall_s,cpu_s,simulated_s,max_kinetic_ratio,"
          "final_kinetic_ratio,max_density_error,crossed,removed,status");
  const std::uint64_t steps = c.quick ? 10000 : 100000;
  for (const auto& o : selected(c)) {
    if (c.options.empty() && !finestFor(o.name) && o.name != "beeman" &&
        o.name != "predictor_corrector") {
      continue;
    }
    TankSetup s;
    s.resolution = 10;
    SimParams p = tankParams(s);
    p.threads = c.threads;
    o.apply(p);
    const StillTankResult r = runStillTank(p, s, steps, 500);
    csv.row(o.name + "," + num(s.resolution) + "," + std::to_string(r.info.steps) + "," +
            std::to_string(r.info.particles) + "," + num(r.info.wallSeconds) + "," +
            num(r.info.cpuSeconds) + "," + num(r.simulatedTime) + "," + num(r.maxKineticRatio) +
            "," + num(r.finalKineticRatio) + "," + num(r.maxDensityError) + "," +
            std::to_string(r.crossed) + "," + std::to_string(r.info.removed) + "," +
            field(r.info.status));
  }
}

/// A column thrown at 5 and 10 m/s (2D), and at 5 m/s in 3D, over an obstacle (a box on the
/// floor in 2D, a vertical cylinder in 3D) at the wall.
void impact(const Config& c) {
  Csv csv(c, "impact",
          "options,dimension,speed,resolution,particles,steps,wall_s,cpu_s,crossed,"
          "into_obstacle,obstacle_contact,removed,unaccounted,mass_change,max_height,"
          "max_density_dev,status");
  struct Run {
    int dim;
    double speed, resolution;
  };
  const std::vector<Run> runs =
      c.quick ? std::vector<Run>{{2, 5, 10}}
              : std::vector<Run>{{2, 5, 20}, {2, 10, 20}, {2, 5, 40}, {2, 10, 40}, {3, 5, 10}};
  for (const auto& o : selected(c)) {
    if (c.options.empty() && o.name != "default" && o.name != "delta_0.1" && !isCandidate(o.name))
      continue;
    for (const Run& run : runs) {
      ImpactSetup s;
      s.obstacle = true;
      s.speed = run.speed;
      s.resolution = run.resolution;
      SimParams p = impactParams(s, run.dim);
      p.threads = c.threads;
      o.apply(p);
      const ImpactResult r = runImpact(p, s);
      csv.row(o.name + "," + std::to_string(run.dim) + "," + num(run.speed) + "," +
              num(run.resolution) + "," + runColumns(r.info) + "," + std::to_string(r.crossed) +
              "," + std::to_string(r.intoObstacle) + "," + std::to_string(r.obstacleContact) + "," +
              std::to_string(r.info.removed) + "," + std::to_string(r.unaccounted) + "," +
              num(r.massChange) + "," + num(r.maxHeight) + "," + num(r.info.maxDensityDeviation) +
              "," + field(r.info.status));
    }
  }
}

/// The dam break from a jittered lattice and with a jittered time step (advanceTo through random
/// intermediate times, so every step size changes): the errors against Martin & Moyce must stay
/// in the band of the unperturbed run.
void perturbed(const Config& c) {
  const MartinMoyce ref(c.data);
  Csv csv(c, "perturbed",
          "options,resolution,position_jitter,dt_jitter,seed,particles,steps,wall_s,cpu_s,"
          "err_front_rms,err_height_rms,status");
  const int seeds = c.quick ? 2 : 5;
  for (const auto& o : selected(c)) {
    if (c.options.empty() && o.name != "default" && !isCandidate(o.name)) continue;
    for (double res : {10.0, 20.0}) {
      for (int seed = 0; seed <= seeds; ++seed) {
        DamBreakSetup s;
        s.resolution = res;
        SimParams p = damBreakParams(s);
        p.threads = c.threads;
        o.apply(p);
        const bool perturb = seed > 0;
        p.positionJitter = perturb ? 0.1 : 0.0;
        p.jitterSeed = static_cast<std::uint64_t>(seed);
        std::mt19937_64 rng(1000 + seed);
        const auto hook = [&](Simulation& sim, double t) {
          // Random intermediate stops: each one shortens a step to land on it.
          std::uniform_real_distribution<double> u(0.0, 1.0);
          while (sim.stats().time < t) {
            const double next = sim.stats().time + 3.0 * u(rng) * sim.estimateTimeStep();
            sim.advanceTo(std::min(next, t));
          }
        };
        const DamBreakResult r = perturb ? runDamBreak(p, s, ref, hook) : runDamBreak(p, s, ref);
        csv.row(o.name + "," + num(res) + "," + num(p.positionJitter) + "," +
                (perturb ? "1" : "0") + "," + std::to_string(seed) + "," + runColumns(r.info) +
                "," + num(r.errors.frontRms) + "," + num(r.errors.heightRms) + "," +
                field(r.info.status));
      }
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  Config c;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "bench_accuracy: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--case") {
      c.cases.insert(value());
    } else if (a == "--options") {
      c.options.insert(value());
    } else if (a == "--quick") {
      c.quick = true;
    } else if (a == "--threads") {
      c.threads = std::stoi(value());
    } else if (a == "--out") {
      c.out = value();
    } else if (a == "--data") {
      c.data = value();
    } else {
      std::fprintf(stderr,
                   "usage: bench_accuracy [--case NAME]... [--options NAME]... [--quick] "
                   "[--threads N] [--out DIR] [--data DIR]\n");
      return a == "--help" || a == "-h" ? 0 : 2;
    }
  }
  const std::vector<std::pair<std::string, void (*)(const Config&)>> cases = {
      {"fit_shift", fitShift},           {"dam_break_2d", damBreak2d},
      {"hydrostatic_2d", hydrostatic2d}, {"taylor_green_2d", taylorGreen2d},
      {"poiseuille_2d", poiseuille2d},   {"dam_break_3d", damBreak3d},
      {"cfl_sweep", cflSweep},           {"still_tank_cfl", stillTankCfl},
      {"still_tank", stillTank},         {"impact", impact},
      {"perturbed", perturbed}};
  try {
    std::filesystem::create_directories(c.out);
    for (const auto& name : c.cases) {
      bool known = false;
      for (const auto& [n, f] : cases)
        known = known || n == name;
      if (!known) throw sluice::InputError("unknown case '" + name + "'");
    }
    for (const auto& [name, run] : cases) {
      // fit_shift only on request: its result is the constant kMartinMoyceLagTau.
      if (c.cases.count(name) || (c.cases.empty() && name != "fit_shift")) run(c);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_accuracy: %s\n", e.what());
    return 2;
  }
  return 0;
}
