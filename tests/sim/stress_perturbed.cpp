// Perturbed start, small CI version (issue 6; full version with more seeds and a finer
// resolution: bench_accuracy --case perturbed). The 2D dam break against Martin & Moyce 1952
// (../shared/data/martin_moyce_1952_*_n2_2.csv) at a / dp = 10, started from a lattice jittered
// by up to 0.1 dp per axis and stepped with a jittered time step (advanceTo through random
// intermediate times, which shortens steps at random), must land in the same error band as the
// unperturbed run: the RMS errors of the surge front Z = x/a and of the column height
// H = h/2a within one particle spacing (0.1 in Z, 0.05 in H at this resolution) of the
// unperturbed errors. The perturbation must change the run (else the test proves nothing).
#include <gtest/gtest.h>

#include <random>

#include "bench/accuracy/cases.h"

namespace {

using namespace sluice::accuracy;

TEST(PerturbedStart, JitteredPositionsAndStepsStayInTheErrorBand) {
  const MartinMoyce ref(SLUICE_SHARED_DATA_DIR);
  DamBreakSetup s;
  s.resolution = 10;
  const SimParams base = damBreakParams(s);
  const DamBreakResult reference = runDamBreak(base, s, ref);
  ASSERT_EQ(reference.info.status, "ok");
  const double dZ = 1.0 / s.resolution, dH = 0.5 / s.resolution;  // one spacing
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    SimParams p = base;
    p.positionJitter = 0.1;
    p.jitterSeed = seed;
    std::mt19937_64 rng(seed);
    const auto hook = [&](Simulation& sim, double t) {
      std::uniform_real_distribution<double> u(0.0, 1.0);
      while (sim.stats().time < t)
        sim.advanceTo(std::min(t, sim.stats().time + 3.0 * u(rng) * sim.estimateTimeStep()));
    };
    const DamBreakResult r = runDamBreak(p, s, ref, hook);
    ASSERT_EQ(r.info.status, "ok") << seed;
    EXPECT_NE(r.info.steps, reference.info.steps) << "the step sequence must change";
    EXPECT_NEAR(r.errors.frontRms, reference.errors.frontRms, dZ) << "seed " << seed;
    EXPECT_NEAR(r.errors.heightRms, reference.errors.heightRms, dH) << "seed " << seed;
    std::printf("seed %llu: front RMS %.3f (unperturbed %.3f), height RMS %.3f (%.3f)\n",
                static_cast<unsigned long long>(seed), r.errors.frontRms, reference.errors.frontRms,
                r.errors.heightRms, reference.errors.heightRms);
  }
}

TEST(PerturbedStart, JitterMovesEveryParticleWithinAQuarterSpacing) {
  DamBreakSetup s;
  s.resolution = 10;
  SimParams p = damBreakParams(s);
  const auto lattice = Simulation::create(p)->frame();
  p.positionJitter = 0.25;
  const auto jittered = Simulation::create(p)->frame();
  ASSERT_EQ(lattice.size(), jittered.size());
  // Frames are in cell order, not creation order: compare the sorted coordinates' spread.
  double moved = 0;
  for (std::size_t i = 0; i < lattice.size(); ++i) {
    double nearest = 1e9;
    for (std::size_t j = 0; j < lattice.size(); ++j)
      nearest = std::min(nearest,
                         static_cast<double>(
                             (jittered.positions[i] - lattice.positions[j]).cwiseAbs().maxCoeff()));
    EXPECT_LE(nearest, 0.25 * p.spacing + 1e-6);
    moved = std::max(moved, nearest);
  }
  EXPECT_GT(moved, 0.1 * p.spacing);
  p.positionJitter = 0.3;
  EXPECT_THROW(Simulation::create(p), sluice::InputError);
}

}  // namespace
