// DFSPH speed: the 3D dam break of scenes/dam_break_3d_dfsph.json at about 60k fluid particles,
// simulated for 1 s, and the same scene with the weakly compressible solver for a short span
// (its cost per simulated second is extrapolated from the steps it takes there). Prints wall and
// process CPU seconds per simulated second (CPU time stays meaningful on a loaded machine),
// steps, iterations of both solves and the density errors.
//
//   bench_dfsph [--spacing DP] [--end T] [--threads N] [--wcsph-end T] [--splishsplash] [--cfl C]
//               [--min-iterations N] [--no-warm-start]
//
// --min-iterations and --no-warm-start set /solver/dfsph/min_iterations and warm_start (the
// scene's defaults otherwise: 2 and on).
//
// --splishsplash runs SPlisHSPlasH's DamBreakModel.json geometry instead (1 m cube of water at
// dp = 1/39 m = 59,319 particles in a 4 x 3 x 1.5 m box, 5 cm above the floor), with its
// settings: max average density error 0.05 %, divergence error 0.1 %, dt = 0.4 dp / v_max,
// max step 5 ms.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <string>

#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::SimParams;
using sluice::sim::Simulation;

struct Options {
  double spacing = 0.0073;  // 27 x 54 x 41 = 59,778 fluid particles
  double end = 1.0;
  double wcsphEnd = 0.02;
  int threads = 2;
  bool splishsplash = false;
  double cfl = 0.8;        ///< DFSPH's Courant factor: the scene format's DFSPH default
  int minIterations = -1;  ///< density solve; < 0: the default
  bool warmStart = true;
};

SimParams dfsphScene(const Options& o) {
  SimParams p;
  p.dimension = 3;
  p.method = sluice::sim::SolverMethod::Dfsph;
  p.smoothingRatio = 1.0;
  p.cfl = o.cfl;
  p.viscosity = sluice::sim::ViscosityType::Xsph;
  p.xsphEpsilon = 0.01;
  p.boundaryLayers = 2;
  p.threads = o.threads;
  p.spacing = o.spacing;
  if (o.minIterations >= 0) p.dfsph.minIterations = o.minIterations;
  p.dfsph.warmStart = o.warmStart;
  if (o.splishsplash) {
    p.spacing = 1.0 / 39.0;
    p.container = Box{{-2.0, 0.0, -0.75}, {2.0, 3.0, 0.75}};
    p.fluid.push_back({Box{{-1.95, 0.05, -0.5}, {-0.95, 1.05, 0.5}}, Eigen::Vector3d::Zero()});
  } else {
    p.container = Box{{0, 0, 0}, {0.8, 0.5, 0.3}};
    p.fluid.push_back({Box{{0, 0, 0}, {0.2, 0.4, 0.3}}, Eigen::Vector3d::Zero()});
  }
  return p;
}

struct Timing {
  double wall = 0, cpu = 0;
};

template <class F>
Timing timed(F&& f) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  f();
  return {std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(),
          static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC};
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::atof(argv[++i]) : 0.0; };
    if (a == "--spacing")
      o.spacing = next();
    else if (a == "--end")
      o.end = next();
    else if (a == "--threads")
      o.threads = static_cast<int>(next());
    else if (a == "--wcsph-end")
      o.wcsphEnd = next();
    else if (a == "--splishsplash")
      o.splishsplash = true;
    else if (a == "--cfl")
      o.cfl = next();
    else if (a == "--min-iterations")
      o.minIterations = static_cast<int>(next());
    else if (a == "--no-warm-start")
      o.warmStart = false;
    else {
      std::fprintf(stderr,
                   "usage: bench_dfsph [--spacing DP] [--end T] [--threads N] "
                   "[--wcsph-end T] [--splishsplash] [--cfl C] [--min-iterations N] "
                   "[--no-warm-start]\n");
      return 2;
    }
  }

  const SimParams p = dfsphScene(o);
  const auto sim = Simulation::create(p);
  const Timing t = timed([&] { sim->advanceTo(o.end); });
  const auto& s = sim->stats();
  const auto& d = s.dfsph;
  std::printf("DFSPH 3D dam break%s: %zu fluid + %zu boundary particles, %d threads\n",
              o.splishsplash ? " (SPlisHSPlasH DamBreakModel geometry)" : "", s.fluidParticles,
              s.boundaryParticles, o.threads);
  std::printf("  simulated %.3f s in %llu steps (dt min %.3g s, mean %.3g s), removed %zu\n",
              s.time, static_cast<unsigned long long>(s.steps), s.minTimeStep,
              s.time / static_cast<double>(s.steps), s.removedParticles);
  std::printf("  wall %.1f s, CPU %.1f s; per simulated second: wall %.1f s, CPU %.1f s\n", t.wall,
              t.cpu, t.wall / s.time, t.cpu / s.time);
  std::printf("  CPU per particle-step %.2f us\n",
              1e6 * t.cpu / (static_cast<double>(s.steps) * static_cast<double>(s.fluidParticles)));
  std::printf(
      "  density solve: iterations mean %.2f max %d, average error mean %.3f %% max %.3f "
      "%% (bound %.3f %%), unconverged %llu\n",
      d.density.iterationsMean(), d.density.iterationsMax, 100 * d.density.errorMean(),
      100 * d.density.errorMax, 100 * d.maxDensityError,
      static_cast<unsigned long long>(d.density.unconverged));
  std::printf("  divergence solve: iterations mean %.2f max %d, average error mean %.3f %%\n",
              d.divergence.iterationsMean(), d.divergence.iterationsMax,
              100 * d.divergence.errorMean());
  std::printf("  measured compression of the summation density: mean %.3f %%, max %.2f %%\n",
              100 * s.meanDensityDeviation, 100 * s.maxDensityDeviation);
  for (const auto& [name, seconds] : s.stageSeconds)
    std::printf("  stage %-16s %.1f s wall\n", name.c_str(), seconds);

  if (o.wcsphEnd > 0.0 && !o.splishsplash) {
    // The weakly compressible solver on the same scene (its default options), for a short
    // span: its step is set by the speed of sound, so its cost per simulated second is steady.
    SimParams w;
    w.dimension = 3;
    w.spacing = o.spacing;
    w.threads = o.threads;
    w.container = p.container;
    w.fluid = p.fluid;
    const auto ws = Simulation::create(w);
    const Timing tw = timed([&] { ws->advanceTo(o.wcsphEnd); });
    const auto& st = ws->stats();
    std::printf(
        "WCSPH same scene: %llu steps to %.3f s (dt %.3g s); per simulated second: wall "
        "%.0f s, CPU %.0f s (extrapolated)\n",
        static_cast<unsigned long long>(st.steps), st.time, st.time / st.steps, tw.wall / st.time,
        tw.cpu / st.time);
    std::printf("DFSPH / WCSPH per simulated second: %.1fx faster by CPU time, %.1fx by wall\n",
                (tw.cpu / st.time) / (t.cpu / s.time), (tw.wall / st.time) / (t.wall / s.time));
  }
  return 0;
}
