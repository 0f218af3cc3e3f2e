// Solver throughput: the dam-break scenes at a few resolutions, N steps on 1 and 2 threads.
// Prints particle-steps per second (fluid particles x steps / wall second, and per CPU second of
// the process, which stays meaningful on a shared machine), time per step, memory per particle
// (all particles, boundary included) and the per-stage split. Median of --repeats runs per row.
//
//   bench_sim [--steps N] [--repeats R] [--quick] [--boundary-forces]
//   (--boundary-forces: the boundary loop also sums wall accelerations, as with a force probe)
//   bench_sim --scenes [--threads T]   (the default scenes end to end, simulation only)
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::SimParams;
using sluice::sim::Simulation;

// Geometry of scenes/dam_break_2d.json and scenes/dam_break_3d.json at a chosen spacing.
SimParams damBreak(int dim, double spacing, int threads) {
  SimParams p;
  p.dimension = dim;
  p.spacing = spacing;
  p.threads = threads;
  if (dim == 2) {
    p.container = Box{{0, 0, 0}, {1.0, 0.6, 0}};
    p.fluid.push_back({Box{{0, 0, 0}, {0.25, 0.5, 0}}, Eigen::Vector3d::Zero()});
  } else {
    p.container = Box{{0, 0, 0}, {0.8, 0.5, 0.3}};
    p.fluid.push_back({Box{{0, 0, 0}, {0.2, 0.4, 0.3}}, Eigen::Vector3d::Zero()});
  }
  return p;
}

struct Row {
  double seconds = 0;
  double cpuSeconds = 0;  // process CPU time: tells a loaded machine from a slow solver
  std::map<std::string, double> stages;
  std::size_t fluid = 0, boundary = 0, bytes = 0;
};

Row runOnce(const SimParams& p, int steps, int warmup) {
  const auto sim = Simulation::create(p);
  // Warm-up lets the column start moving, so that the neighbour counts are those of a flow.
  for (int i = 0; i < warmup; ++i)
    sim->step();
  const auto before = sim->stats().stageSeconds;
  const auto t0 = std::chrono::steady_clock::now();
  const std::clock_t c0 = std::clock();
  for (int i = 0; i < steps; ++i)
    sim->step();
  Row r;
  r.cpuSeconds = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (const auto& [name, s] : sim->stats().stageSeconds) {
    const auto it = before.find(name);
    r.stages[name] = s - (it == before.end() ? 0.0 : it->second);
  }
  r.fluid = sim->stats().fluidParticles;
  r.boundary = sim->stats().boundaryParticles;
  r.bytes = sim->memoryBytes();
  return r;
}

// The solver part of the default scenes, from t = 0 to their end time.
int runScenes(int threads) {
  struct Scene {
    const char* name;
    int dim;
    double spacing, end;
  };
  for (const Scene& s :
       {Scene{"dam_break_2d", 2, 0.00625, 1.0}, Scene{"dam_break_3d", 3, 0.01, 1.5}}) {
    const auto t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    const auto sim = Simulation::create(damBreak(s.dim, s.spacing, threads));
    sim->advanceTo(s.end);
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    const auto& st = sim->stats();
    std::printf(
        "%s: fluid %zu boundary %zu steps %llu min dt %.3g s, density deviation max %.4f mean "
        "%.4f, removed %zu, wall %.1f s, cpu %.1f s\n",
        s.name, st.fluidParticles, st.boundaryParticles, static_cast<unsigned long long>(st.steps),
        st.minTimeStep, st.maxDensityDeviation, st.meanDensityDeviation, st.removedParticles, wall,
        cpu);
    for (const auto& [name, sec] : st.stageSeconds)
      std::printf("  %s %.2f s\n", name.c_str(), sec);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  int steps = 100, repeats = 3;
  bool quick = false, scenes = false, boundaryForces = false;
  int threads = 0;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--steps") && i + 1 < argc) {
      steps = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) {
      repeats = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--quick")) {
      quick = true;
    } else if (!std::strcmp(argv[i], "--boundary-forces")) {
      boundaryForces = true;
    } else if (!std::strcmp(argv[i], "--scenes")) {
      scenes = true;
    } else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) {
      threads = std::atoi(argv[++i]);
    } else {
      std::fprintf(
          stderr,
          "usage: bench_sim [--steps N] [--repeats R] [--quick] [--boundary-forces] | --scenes "
          "[--threads T]\n");
      return 1;
    }
  }
  if (scenes) return runScenes(threads);
  struct Case {
    int dim;
    double spacing;
  };
  std::vector<Case> cases = {{2, 0.005}, {2, 0.0025}, {3, 0.01}, {3, 0.006}};
  if (quick) cases = {{2, 0.005}, {3, 0.01}};

  std::printf("hardware threads: %u; %d steps after 20 warm-up steps, median of %d runs\n",
              std::thread::hardware_concurrency(), steps, repeats);
  std::printf("%-3s %-8s %-8s %-9s %-7s %-10s %-10s %-9s %-7s %s\n", "dim", "spacing", "fluid",
              "boundary", "threads", "Mpart-st/s", "per-cpu-s", "ms/step", "B/part",
              "stages (s): ...");
  for (const Case& c : cases) {
    for (int t : {1, 2}) {
      std::vector<Row> rows;
      for (int r = 0; r < repeats; ++r) {
        SimParams p = damBreak(c.dim, c.spacing, t);
        p.boundaryForces = boundaryForces;
        rows.push_back(runOnce(p, steps, 20));
      }
      std::sort(rows.begin(), rows.end(),
                [](const Row& a, const Row& b) { return a.seconds < b.seconds; });
      const Row& m = rows[rows.size() / 2];
      const double rate = static_cast<double>(m.fluid) * steps / m.seconds / 1e6;
      const double cpuRate = static_cast<double>(m.fluid) * steps / m.cpuSeconds / 1e6;
      std::printf("%-3d %-8.4g %-8zu %-9zu %-7d %-10.3f %-10.3f %-9.3f %-7zu", c.dim, c.spacing,
                  m.fluid, m.boundary, t, rate, cpuRate, 1e3 * m.seconds / steps,
                  m.bytes / (m.fluid + m.boundary));
      for (const auto& [name, s] : m.stages)
        std::printf(" %s %.3f", name.c_str(), s);
      std::printf("\n");
      std::fflush(stdout);
    }
  }
  return 0;
}
