// Probes on hand-built frames with known answers (docs/probes.md, docs/validation.md):
// kernel sums inside a lattice, the free-surface gauge on a block of known height, Shepard
// interpolation of constant and linear fields, surge front and highest point, and the sample
// schedule of rates that do not divide each other.
#include <gtest/gtest.h>

#include <cmath>

#include "common/errors.h"
#include "sim/probes.h"

namespace {

using namespace sluice::sim;

/// A block [0, w] x [0, hgt] (x [0, d] in 3D) of particles on the lattice (i + 1/2) dp, at rest
/// density, in a container whose floor is y = 0.
ParticleFrame block(int dim, double dp, double w, double hgt, double d = 0.0) {
  ParticleFrame f;
  f.dimension = dim;
  f.spacing = dp;
  f.smoothingLength = 1.3 * dp;
  f.restDensity = 1000.0;
  f.particleMass = 1000.0 * std::pow(dp, dim);
  f.container = Box{{0, 0, 0}, {w, 2 * hgt, dim == 3 ? d : 0.0}};
  const int nx = static_cast<int>(std::lround(w / dp)),
            ny = static_cast<int>(std::lround(hgt / dp));
  const int nz = dim == 3 ? static_cast<int>(std::lround(d / dp)) : 1;
  for (int k = 0; k < nz; ++k) {
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const float z = dim == 3 ? static_cast<float>((k + 0.5) * dp) : 0.0f;
        f.positions.emplace_back(static_cast<float>((i + 0.5) * dp),
                                 static_cast<float>((j + 0.5) * dp), z);
        f.velocities.emplace_back(0.0f, 0.0f, 0.0f);
        f.densities.push_back(1000.0f);
        f.pressures.push_back(0.0f);
      }
    }
  }
  return f;
}

TEST(Probes, KernelSumInsideALatticeIsTheRestDensity) {
  for (int dim : {2, 3}) {
    const ParticleFrame f = block(dim, 0.02, 0.4, 0.4, 0.4);
    for (KernelType k : {KernelType::CubicSpline, KernelType::Wendland, KernelType::Quadratic}) {
      const FrameSampler s(f, k);
      // Lattice sums of these kernels at h = 1.3 dp are within about 1 % of the integral.
      EXPECT_NEAR(s.massDensity({0.2, 0.2, dim == 3 ? 0.2 : 0.0}), 1000.0, 15.0)
          << "dim " << dim << " kernel " << static_cast<int>(k);
      // Far outside: no neighbours at all.
      EXPECT_EQ(s.massDensity({5.0, 5.0, 0.0}), 0.0);
    }
  }
}

TEST(Probes, GaugeFindsTheTopOfABlock) {
  // The kernel sum of a half-space is half the bulk value exactly at its face, which for a
  // lattice at (j + 1/2) dp is y = H. Lattice discreteness moves the crossing by a small
  // fraction of dp: tolerance 0.1 dp.
  for (int dim : {2, 3}) {
    const double dp = 0.02, height = 0.3;
    const ParticleFrame f = block(dim, dp, 0.4, height, 0.2);
    const FrameSampler s(f, KernelType::CubicSpline);
    EXPECT_NEAR(s.gaugeElevation(0.2, 0.1, 0.0), height, 0.1 * dp) << dim;
    EXPECT_NEAR(s.gaugeElevation(0.13, 0.07, 0.001), height, 0.1 * dp) << dim;
    // A dry line (beyond the block by more than a support) reads the floor.
    EXPECT_EQ(s.gaugeElevation(1.0, 0.1, 0.0), 0.0) << dim;
  }
}

TEST(Probes, GaugeIgnoresSprayAboveTheSurface) {
  ParticleFrame f = block(2, 0.02, 0.4, 0.2);
  // A lone droplet high above: it never raises the kernel sum to half the rest density.
  f.positions.emplace_back(0.2f, 0.35f, 0.0f);
  f.velocities.emplace_back(0.0f, 0.0f, 0.0f);
  f.densities.push_back(1000.0f);
  f.pressures.push_back(0.0f);
  const FrameSampler s(f, KernelType::Wendland);
  EXPECT_NEAR(s.gaugeElevation(0.2, 0.0, 0.0), 0.2, 0.002);
}

TEST(Probes, ShepardInterpolationIsExactForConstantsAndLinearInTheBulk) {
  ParticleFrame f = block(3, 0.02, 0.3, 0.3, 0.3);
  for (std::size_t i = 0; i < f.size(); ++i) {
    f.velocities[i] = Eigen::Vector3f(0.7f, -0.2f, 0.1f);
    f.pressures[i] = 1000.0f * 9.81f * (0.3f - f.positions[i].y());
    f.densities[i] = 1000.0f + 0.01f * static_cast<float>(i % 7);  // uneven volumes
  }
  const FrameSampler s(f, KernelType::CubicSpline);
  // Inside: a constant is reproduced to float rounding; a linear field exactly at a symmetric
  // neighbourhood (uneven volumes break the symmetry by 1e-5 relative).
  const auto v = s.interpolate({0.15, 0.12, 0.15});
  EXPECT_NEAR(v.velocity.x(), 0.7, 1e-6);
  EXPECT_NEAR(v.velocity.y(), -0.2, 1e-6);
  EXPECT_NEAR(v.velocity.z(), 0.1, 1e-6);
  EXPECT_NEAR(v.pressure, 1000.0 * 9.81 * (0.3 - 0.12), 0.01);
  EXPECT_NEAR(v.shepard, 1.0, 0.015);
  // At the free surface the Shepard sum is about one half; in air it is 0 and values are NaN.
  EXPECT_NEAR(s.interpolate({0.15, 0.3, 0.15}).shepard, 0.5, 0.05);
  const auto air = s.interpolate({0.15, 1.0, 0.15});
  EXPECT_EQ(air.shepard, 0.0);
  EXPECT_TRUE(std::isnan(air.pressure));
  EXPECT_TRUE(std::isnan(air.velocity.x()));
}

TEST(Probes, SurgeFrontAndHighestPoint) {
  ParticleFrame f = block(2, 0.01, 0.25, 0.5);
  EXPECT_NEAR(surgeFront(f, 0, +1, 0.0), 0.25, 1e-6);  // last centre 0.245 + dp / 2
  EXPECT_NEAR(surgeFront(f, 0, -1, 0.0), 0.0, 1e-6);
  const HighestPoint h0 = highestPoint(f);
  EXPECT_NEAR(h0.top, 0.5, 1e-6);
  // A droplet ahead and above: the band keeps the front on the floor, the highest point sees it.
  f.positions.emplace_back(0.6f, 0.3f, 0.0f);
  EXPECT_NEAR(surgeFront(f, 0, +1, 0.02), 0.25, 1e-6);
  EXPECT_NEAR(surgeFront(f, 0, +1, 0.0), 0.605, 1e-6);
  f.positions.emplace_back(0.1f, 0.8f, 0.0f);
  const HighestPoint h = highestPoint(f);
  EXPECT_NEAR(h.top, 0.805, 1e-6);
  EXPECT_NEAR(h.position.x(), 0.1, 1e-6);
  ParticleFrame empty = f;
  empty.positions.clear();
  EXPECT_TRUE(std::isnan(surgeFront(empty, 0, 1, 0.0)));
  EXPECT_TRUE(std::isnan(highestPoint(empty).top));
}

TEST(Probes, ColumnsPerKindAndDimension) {
  ProbeDef d;
  d.kind = ProbeKind::Point;
  EXPECT_EQ(probeColumns(d, 2), (std::vector<std::string>{"time", "vx", "vy", "p", "shepard"}));
  d.kind = ProbeKind::Force;
  EXPECT_EQ(probeColumns(d, 3), (std::vector<std::string>{"time", "fx", "fy", "fz"}));
  d.kind = ProbeKind::Gauge;
  EXPECT_EQ(probeColumns(d, 3), (std::vector<std::string>{"time", "elevation"}));
}

/// A stand-in simulation: a fixed frame at a settable time, and a constant wall force.
class FakeSimulation final : public Simulation {
 public:
  explicit FakeSimulation(ParticleFrame f) : mFrame(std::move(f)) {}
  void advanceTo(double t) override { mStats.time = t; }
  ParticleFrame frame() const override {
    ParticleFrame f = mFrame;
    f.time = mStats.time;
    return f;
  }
  const SimStats& stats() const override { return mStats; }
  double estimateTimeStep() const override { return 1e-3; }
  double soundSpeed() const override { return 10.0; }
  void step() override {}
  ParticleFrame lastGoodFrame() const override { return frame(); }
  double smoothingLength() const override { return mFrame.smoothingLength; }
  std::size_t memoryBytes() const override { return 0; }
  void setFluidVelocity(std::size_t, const Eigen::Vector3d&) override {}
  BoundaryForce boundaryForce(const Box& region) const override {
    BoundaryForce f;
    f.force = Eigen::Vector3d(1.0, -2.0, 0.0) * (region.max.x() - region.min.x());
    f.particles = 7;
    return f;
  }

 private:
  ParticleFrame mFrame;
  SimStats mStats;
};

TEST(Probes, ScheduleOfRatesThatDoNotDivideEachOther) {
  ProbeDef a, b, c;
  a.kind = ProbeKind::Front;
  a.name = "a";
  a.rate = 10.0;  // 0, 0.1, ..., 1.0: 11 samples
  b.kind = ProbeKind::Highest;
  b.name = "b";
  b.rate = 4.0;  // 0, 0.25, ..., 1.0: 5 samples
  c.kind = ProbeKind::Force;
  c.name = "c";
  c.rate = 3.0;  // 0, 1/3, 2/3, 1: 4 samples
  c.region = Box{{0, 0, 0}, {2, 1, 0}};
  ProbeRecorder rec({a, b, c}, 2, KernelType::CubicSpline, 1.0);
  EXPECT_TRUE(rec.needsBoundaryForces());
  FakeSimulation sim(block(2, 0.05, 0.25, 0.25));
  // The run loop: advance to the next sample time, take what is due.
  std::vector<double> times;
  for (double t = rec.nextSampleTime(); std::isfinite(t); t = rec.nextSampleTime()) {
    ASSERT_LT(times.size(), 100u);
    times.push_back(t);
    sim.advanceTo(t);
    EXPECT_GE(rec.sampleDue(sim), 1u) << t;
  }
  // Union of the three schedules: 0, 0.1, 0.2, 0.25, 0.3, 1/3, ... 1.0.
  EXPECT_EQ(times.size(), 15u);
  EXPECT_EQ(rec.sampleCount(), 11u + 5u + 4u);
  const auto& s = rec.series();
  ASSERT_EQ(s.size(), 3u);
  ASSERT_EQ(s[0].rows.size(), 11u);
  ASSERT_EQ(s[1].rows.size(), 5u);
  ASSERT_EQ(s[2].rows.size(), 4u);
  for (std::size_t k = 0; k < 11; ++k)
    EXPECT_NEAR(s[0].rows[k][0], 0.1 * static_cast<double>(k), 1e-12);
  EXPECT_NEAR(s[2].rows[1][0], 1.0 / 3.0, 1e-12);
  EXPECT_NEAR(s[0].rows[3][1], 0.25, 1e-6);  // the front of the block
  EXPECT_NEAR(s[1].rows[2][1], 0.25, 1e-6);  // its top
  EXPECT_DOUBLE_EQ(s[2].rows[0][1], 2.0);    // force x of the stand-in
  EXPECT_DOUBLE_EQ(s[2].rows[0][2], -4.0);
  EXPECT_EQ(s[2].boundaryParticles, 7u);
  // Nothing is due once the schedule is done, and a bad rate is refused.
  EXPECT_EQ(rec.sampleDue(sim), 0u);
  ProbeDef bad = a;
  bad.rate = 0.0;
  EXPECT_THROW(ProbeRecorder({bad}, 2, KernelType::CubicSpline, 1.0), sluice::InputError);
}

TEST(Probes, ResumeContinuesTheScheduleAfterTheRowsKept) {
  ProbeDef a;
  a.kind = ProbeKind::Front;
  a.name = "a";
  a.rate = 10.0;
  ProbeDef b = a;
  b.name = "b";
  b.rate = 4.0;
  ProbeRecorder rec({a, b}, 2, KernelType::CubicSpline, 1.0);
  // An interrupted run wrote a up to t = 0.6 (7 rows), b only up to 0.25 (2 of 3 rows due by
  // 0.5); it resumes at t = 0.5.
  std::vector<std::vector<double>> ra, rb;
  for (int k = 0; k <= 6; ++k)
    ra.push_back({0.1 * k, 1.0});
  rb = {{0.0, 1.0}, {0.25, 1.0}};
  EXPECT_EQ(rec.resume(0.5, {ra, rb}), 1u);    // b's sample at 0.5 is lost
  EXPECT_EQ(rec.series()[0].rows.size(), 6u);  // 0.6 dropped: taken again
  EXPECT_EQ(rec.sampleCount(), 8u);
  EXPECT_NEAR(rec.nextSampleTime(), 0.6, 1e-12);
  FakeSimulation sim(block(2, 0.05, 0.25, 0.25));
  for (double t = rec.nextSampleTime(); std::isfinite(t); t = rec.nextSampleTime()) {
    sim.advanceTo(t);
    rec.sampleDue(sim);
  }
  ASSERT_EQ(rec.series()[0].rows.size(), 11u);
  ASSERT_EQ(rec.series()[1].rows.size(), 4u);  // 0, 0.25, then 0.75 and 1.0
  EXPECT_NEAR(rec.series()[1].rows[2][0], 0.75, 1e-12);
  EXPECT_THROW(rec.resume(0.5, {ra}), sluice::InputError);
}

}  // namespace
