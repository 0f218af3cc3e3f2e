// The memory guard (app/memory_guard.h): the estimate made from the scene alone is close to what
// the solver then allocates (Simulation::memoryBytes), a scene over the limit is refused with the
// estimate and the limit's source, and the limit follows RLIMIT_AS when that is the smallest.
#include <gtest/gtest.h>

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <limits>
#include <string>

#include "app/memory_guard.h"
#include "app/scene.h"
#include "common/errors.h"
#include "sim/simulation.h"

namespace {

using namespace sluice::app;

Scene sceneText(int dim, double length, double spacing, double fluid) {
  const std::string z = dim == 3 ? ", 1" : "";
  const std::string z0 = dim == 3 ? ", 0" : "";
  const std::string f = std::to_string(fluid);
  const std::string text =
      "{ \"dimension\": " + std::to_string(dim) + ", \"container\": { \"min\": [0, 0" + z0 +
      "], \"max\": [" + std::to_string(length) + ", 1" + z + "] }, \"fluid\": [ { \"min\": [0, 0" +
      z0 + "], \"max\": [" + f + ", " + f + (dim == 3 ? ", " + f : "") +
      "] } ], \"solver\": { \"spacing\": " + std::to_string(spacing) + " } }";
  return parseScene(text, "m.json", "m.json");
}

// The constants are rounded-up measurements: the estimate may not fall short of the solver's own
// count by more than 10 % (the guard would let a scene through that then does not fit), nor
// exceed it by more than a factor 2.5 (it would refuse scenes that fit).
TEST(MemoryGuard, EstimateIsCloseToTheSolversAllocation) {
  struct Case {
    int dim;
    double length, spacing, fluid;
  };
  for (const Case c : {Case{3, 1, 0.02, 0.5}, Case{3, 4, 0.02, 0.5}, Case{3, 1, 0.025, 0.9},
                       Case{2, 1, 0.005, 0.5}, Case{2, 4, 0.005, 0.5}, Case{2, 1, 0.004, 0.9}}) {
    SCOPED_TRACE(std::to_string(c.dim) + "D, container " + std::to_string(c.length) + ", spacing " +
                 std::to_string(c.spacing));
    const Scene scene = sceneText(c.dim, c.length, c.spacing, c.fluid);
    const MemoryEstimate e = estimateMemory(scene);
    const auto sim = sluice::sim::Simulation::create(scene.sim);
    const double actual = static_cast<double>(sim->memoryBytes());
    EXPECT_NEAR(e.fluidParticles, static_cast<double>(sim->stats().fluidParticles), 0.5);
    EXPECT_NEAR(e.boundaryParticles, static_cast<double>(sim->stats().boundaryParticles),
                0.15 * static_cast<double>(sim->stats().boundaryParticles));
    EXPECT_GE(e.bytes(), 0.9 * actual) << e.describe() << " vs " << actual;
    EXPECT_LE(e.bytes(), 2.5 * actual) << e.describe() << " vs " << actual;
  }
}

TEST(MemoryGuard, RefusesWithTheEstimateAndTheLimit) {
  const Scene scene = sceneText(3, 1, 0.02, 0.5);
  const double need = estimateMemory(scene).bytes();
  EXPECT_NO_THROW(checkMemory(scene, {need * 1.01, "test"}));
  try {
    checkMemory(scene, {need * 0.5, "RLIMIT_AS (ulimit -v)"});
    ADD_FAILURE() << "not refused";
  } catch (const sluice::InputError& e) {
    const std::string m = e.what();
    EXPECT_EQ(m.rfind("m.json: the solver would need about ", 0), 0u) << m;
    EXPECT_NE(m.find("15625 fluid particles x 800 B"), std::string::npos) << m;
    EXPECT_NE(m.find("this process may use (RLIMIT_AS (ulimit -v))"), std::string::npos) << m;
  }
  // A huge container with a little water: the walls and the grid are what does not fit.
  const Scene box = sceneText(3, 1e5, 0.01, 0.1);
  EXPECT_GT(estimateMemory(box).boundaryParticles, 1e9);
  EXPECT_THROW(checkMemory(box, {64e9, "test"}), sluice::InputError);
}

TEST(MemoryGuard, LimitIsTheSmallestAndFollowsRlimitAs) {
  const MemoryLimit limit = memoryLimit();
  EXPECT_TRUE(std::isfinite(limit.bytes)) << "no /proc/meminfo?";
  EXPECT_GT(limit.bytes, 0.0);
  // In a child: lower RLIMIT_AS to 256 MiB above what the process already maps.
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    rlimit as{};
    getrlimit(RLIMIT_AS, &as);
    const MemoryLimit before = memoryLimit();
    const double room = 256.0 * 1024 * 1024;
    // VmSize is read by memoryLimit itself; raise the limit from the current address space.
    std::FILE* f = std::fopen("/proc/self/status", "r");
    double vm = 0;
    char line[256];
    while (f && std::fgets(line, sizeof line, f))
      if (std::sscanf(line, "VmSize: %lf kB", &vm) == 1) break;
    if (f) std::fclose(f);
    as.rlim_cur = static_cast<rlim_t>(vm * 1024 + room);
    if (setrlimit(RLIMIT_AS, &as) != 0) _exit(10);
    const MemoryLimit after = memoryLimit();
    if (after.source != "RLIMIT_AS (ulimit -v)") _exit(11);
    if (!(after.bytes > 0.5 * room && after.bytes <= room)) _exit(12);
    if (!(after.bytes < before.bytes)) _exit(13);
    _exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "10 setrlimit, 11 source, 12 bytes, 13 not smaller";
}

}  // namespace
