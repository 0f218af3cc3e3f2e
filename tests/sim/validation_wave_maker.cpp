// Piston wave maker against linear wave-maker theory (2D). A piston at the left end of a flume
// of still water d = 0.2 m deep strokes sinusoidally, s(t) = (S/2) sin(2 pi t / T) after a 1 s
// ramp; linear theory (Biesel 1951; Dean & Dalrymple 1991, section 6.2, eq. 6.16) gives the
// height of the progressive wave it makes:
//   H / S = 2 (cosh 2kd - 1) / (sinh 2kd + 2kd),   omega^2 = g k tanh kd.
// The wave is measured by free-surface gauges (FrameSampler::gaugeElevation, the kernel-summed
// mass crossing half the rest density) 0.5 m = 2.5 d and 1.0 m in front of the piston, beyond
// the piston's evanescent modes (the first decays as exp(-k_1 x) with k_1 d > pi / 2, below
// 2e-3 at 0.5 m): the height is twice the amplitude of the first harmonic of the elevation,
// fitted by least squares over two whole periods after the ramp and before the wave reflected
// by the far wall comes back. Tolerances and reached errors: docs/validation.md, "Wave maker".
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

#include "sim/probes.h"
#include "sim/simulation.h"

namespace {

using namespace sluice::sim;

constexpr double kPi = std::numbers::pi;
constexpr double kG = 9.81;

/// Wavenumber of the linear dispersion relation omega^2 = g k tanh(k d) (Newton).
double waveNumber(double omega, double depth) {
  double k = omega * omega / kG;  // deep water start
  for (int i = 0; i < 50; ++i) {
    const double t = std::tanh(k * depth);
    const double f = kG * k * t - omega * omega;
    const double df = kG * t + kG * k * depth * (1.0 - t * t);
    k -= f / df;
  }
  return k;
}

/// Biesel's piston transfer function H / S.
double pistonHeightOverStroke(double kd) {
  return 2.0 * (std::cosh(2.0 * kd) - 1.0) / (std::sinh(2.0 * kd) + 2.0 * kd);
}

struct Flume {
  double alpha = 0.02;
  double delta = 0.1;
  bool laminar = false;  ///< laminar viscosity nu = 1e-6 (water) instead of artificial
  double spacing = 0.01;
  double depth = 0.2;
  double period = 1.0;
  double stroke = 0.04;  ///< S, m (twice the amplitude)
  double length = 2.5;   ///< from the piston face to the far wall, m
  double soundSpeed = 10.0;
};

SimParams flume(const Flume& fl) {
  SimParams p;
  p.dimension = 2;
  p.spacing = fl.spacing;
  // The options of scenes/wave_maker_2d.json.
  p.kernel = KernelType::Wendland;
  p.alpha = fl.alpha;
  p.densityDiffusion = fl.delta;
  if (fl.laminar) {
    p.viscosity = ViscosityType::Laminar;
    p.laminarViscosity = 1e-6;
  }
  // c0 = 10 m/s is 7 times the shallow-water wave speed sqrt(g d) and 60 times the largest
  // fluid speed (the orbital velocity, about 0.15 m/s).
  p.soundSpeed = fl.soundSpeed;
  const double face = 0.08;
  p.container = Box{{0, 0, 0}, {face + fl.length, 0.45, 0}};
  p.fluid = {{Box{{face, 0, 0}, {face + fl.length, fl.depth, 0}}, Eigen::Vector3d::Zero()}};
  Obstacle piston;
  piston.box = Box{{0.03, 0, 0}, {face, 0.4, 0}};
  piston.motion.type = MotionType::Piston;
  piston.motion.axis = {1, 0, 0};
  piston.motion.amplitude = 0.5 * fl.stroke;
  piston.motion.period = fl.period;
  piston.motion.ramp = 1.0;
  p.obstacles = {piston};
  p.endTime = 4.5;
  return p;
}

struct Measured {
  std::vector<double> heights;  ///< per gauge: 2 x first-harmonic amplitude, m
  double theory = 0;            ///< Biesel, m
};

Measured measureWave(const Flume& fl, const std::vector<double>& gaugesFromFace, double t0,
                     int periods) {
  const SimParams p = flume(fl);
  const auto sim = Simulation::create(p);
  const double rate = 50.0;
  std::vector<double> ts;
  std::vector<std::vector<double>> eta(gaugesFromFace.size());
  for (int i = 1;; ++i) {
    const double t = i / rate;
    if (t > t0 + periods * fl.period + 1e-9) break;
    sim->advanceTo(t);
    if (t < t0 - 1e-9) continue;
    const FrameSampler sampler(sim->frame(), p.kernel);
    ts.push_back(t);
    for (std::size_t g = 0; g < gaugesFromFace.size(); ++g) {
      eta[g].push_back(sampler.gaugeElevation(0.08 + gaugesFromFace[g], 0.0, 0.25 * p.spacing) -
                       fl.depth);
    }
  }
  const double omega = 2.0 * kPi / fl.period;
  const double kd = waveNumber(omega, fl.depth) * fl.depth;
  Measured m;
  m.theory = pistonHeightOverStroke(kd) * fl.stroke;
  for (std::size_t g = 0; g < gaugesFromFace.size(); ++g) {
    // Least squares of eta = c + a cos(wt) + b sin(wt) over whole periods (orthogonal sums; the
    // last sample repeats the first phase).
    double a = 0, b = 0;
    const double n = static_cast<double>(ts.size() - 1);
    for (std::size_t i = 0; i + 1 < ts.size(); ++i) {
      a += 2.0 * eta[g][i] * std::cos(omega * ts[i]) / n;
      b += 2.0 * eta[g][i] * std::sin(omega * ts[i]) / n;
    }
    m.heights.push_back(2.0 * std::hypot(a, b));
    std::printf(
        "dp %.4f m, kd %.3f, gauge %.2f m from the piston: H %.4f m, Biesel %.4f m "
        "(H/S %.3f vs %.3f, %+.1f %%)\n",
        fl.spacing, kd, gaugesFromFace[g], m.heights[g], m.theory, m.heights[g] / fl.stroke,
        m.theory / fl.stroke, 100.0 * (m.heights[g] / m.theory - 1.0));
  }
  return m;
}

TEST(WaveMaker, TheoryIsRight) {
  // Dean & Dalrymple (1991), Figure 6.4: H/S -> kd in shallow water, -> 2 in deep water.
  EXPECT_NEAR(pistonHeightOverStroke(0.01), 0.01, 1e-4);
  EXPECT_NEAR(pistonHeightOverStroke(10.0), 2.0, 1e-6);
  const double k = waveNumber(2.0 * kPi, 0.2);
  EXPECT_NEAR(kG * k * std::tanh(0.2 * k), 4.0 * kPi * kPi, 1e-9);
}

TEST(WaveMaker, PistonWaveHeightFollowsBiesel) {
  // Gauges 0.5 m and 1.0 m in front of the piston, sampled at 50 Hz over t = 2.5-4.5 s (the
  // ramp ends at 1 s; the reflection from the far wall is back at the first gauge after about
  // 4.9 s at the group velocity 0.92 m/s). Measured: -7.1 % at 0.5 m and -14.3 % at 1.0 m: the
  // wave loses height as it travels (numerical damping of the SPH wave, about 7 % per 0.5 m);
  // extrapolated back to the piston face with exponential damping, H0 = H1^2 / H2 is +0.6 % from
  // Biesel. Tolerances: 12 % at the first gauge, 5 % for the extrapolated source height, and the
  // far gauge must be lower (docs/validation.md, "Wave maker").
  Flume fl;
  fl.alpha = 0.01;
  const Measured m = measureWave(fl, {0.5, 1.0}, 2.5, 2);
  const double h0 = m.heights[0] * m.heights[0] / m.heights[1];
  std::printf("extrapolated to the piston face: H0 %.4f m (%+.1f %% from Biesel)\n", h0,
              100.0 * (h0 / m.theory - 1.0));
  EXPECT_NEAR(m.heights[0], m.theory, 0.12 * m.theory);
  EXPECT_LT(m.heights[1], m.heights[0]);
  EXPECT_NEAR(h0, m.theory, 0.05 * m.theory);
}

}  // namespace
