// Hydrostatic tank (2D and 3D): a water column at rest in a closed-bottom tank, settled for 1.5 s
// under gravity (artificial viscosity alpha = 0.05 to damp the start-up sloshing; default options
// otherwise, and a second option set), must keep every particle inside
// the walls and show the hydrostatic pressure p = rho0 g (H - y).
//
// Tolerances, stated here and in docs/solver.md:
// - no fluid particle beyond the first boundary layer (container face minus half a spacing);
// - the column height H is the initial water top; pressure is averaged in horizontal bins of
//   two spacings over the central half of the tank (away from the side walls), from 3 spacings
//   below the surface (kernel truncation) to 3 spacings above the floor (the dynamic boundary);
//   every bin must match rho0 g (H - y) within 3 % of the bottom pressure rho0 g H;
// - the settled fluid must be at rest: the largest speed below 2 % of sqrt(g H).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::SimParams;
using sluice::sim::Simulation;

struct Result {
  double worstPressureError = 0;  // fraction of rho0 g H
  double maxSpeed = 0;
  int crossed = 0;
  std::size_t removed = 0;
};

Result settle(SimParams p, sluice::sim::Lattice lattice = sluice::sim::Lattice::SimpleCubic,
              int dim = 2, double duration = 1.5) {
  const double width = 0.4, height = 0.3, depth = 0.12, dp = p.spacing;
  p.dimension = dim;
  p.alpha = 0.05;
  p.container = Box{{0, 0, 0}, {width, 0.45, dim == 3 ? depth : 0.0}};
  p.fluid = {{Box{{0, 0, 0}, {width, height, dim == 3 ? depth : 0.0}}, Eigen::Vector3d::Zero()}};
  p.fluid[0].lattice = lattice;
  const auto sim = Simulation::create(p);
  sim->advanceTo(duration);
  const auto f = sim->frame();
  Result r;
  r.removed = sim->stats().removedParticles;
  const double g = 9.81, rho0 = p.restDensity;
  const int bins = static_cast<int>(height / (2 * dp));
  std::vector<double> sum(bins, 0.0);
  std::vector<int> count(bins, 0);
  for (std::size_t i = 0; i < f.positions.size(); ++i) {
    const Eigen::Vector3f x = f.positions[i];
    if (x.x() < -0.5 * dp || x.x() > width + 0.5 * dp || x.y() < -0.5 * dp) ++r.crossed;
    if (dim == 3 && (x.z() < -0.5 * dp || x.z() > depth + 0.5 * dp)) ++r.crossed;
    r.maxSpeed = std::max(r.maxSpeed, static_cast<double>(f.velocities[i].norm()));
    if (x.x() < 0.25 * width || x.x() > 0.75 * width) continue;
    // 3D: the central half of the depth too, away from the front and back walls.
    if (dim == 3 && (x.z() < 0.25 * depth || x.z() > 0.75 * depth)) continue;
    const int b = static_cast<int>(x.y() / (2 * dp));
    if (b < 0 || b >= bins) continue;
    sum[b] += f.pressures[i];
    count[b] += 1;
  }
  for (int b = 0; b < bins; ++b) {
    const double y = (b + 0.5) * 2 * dp;
    if (y < 3 * dp || y > height - 3 * dp || count[b] == 0) continue;
    const double expected = rho0 * g * (height - y);
    const double measured = sum[b] / count[b];
    r.worstPressureError =
        std::max(r.worstPressureError, std::abs(measured - expected) / (rho0 * g * height));
  }
  return r;
}

void expectHydrostatic(const Result& r, const char* what, double tolerance = 0.03) {
  EXPECT_EQ(r.crossed, 0) << what;
  EXPECT_EQ(r.removed, 0u) << what;
  EXPECT_LT(r.worstPressureError, tolerance) << what;
  EXPECT_LT(r.maxSpeed, 0.02 * std::sqrt(9.81 * 0.3)) << what;
  std::printf("%s: worst pressure error %.4f of rho0 g H, max speed %.4f m/s\n", what,
              r.worstPressureError, r.maxSpeed);
}

TEST(Hydrostatic, DefaultOptions2D) {
  SimParams p;
  p.spacing = 0.01;
  expectHydrostatic(settle(p), "cubic spline, Tait, symplectic, artificial");
}

TEST(Hydrostatic, WendlandVerletLinear2D) {
  SimParams p;
  p.spacing = 0.01;
  p.kernel = sluice::sim::KernelType::Wendland;
  p.integrator = sluice::sim::Integrator::Verlet;
  p.eos = sluice::sim::EquationOfState::Linear;
  expectHydrostatic(settle(p), "Wendland, linear, Verlet, artificial");
}

TEST(Hydrostatic, BodyCentredLattice2D) {
  // The bcc block's particle mass (rho0 * volume / count) sets the pressure gradient the column
  // settles to: a wrong mass would scale the pressure profile by the same factor.
  SimParams p;
  p.spacing = 0.01;
  expectHydrostatic(settle(p, sluice::sim::Lattice::BodyCentredCubic),
                    "bcc lattice, cubic spline, Tait, symplectic, artificial");
}

TEST(Hydrostatic, DefaultOptions3D) {
  // A 0.4 x 0.3 x 0.12 m column at dp = 0.02 m (20 x 15 x 6 particles), settled for 1 s: the
  // same checks and the same 3 % tolerance in 3D, bins over the central quarter of the floor
  // area (reached 2.0 %).
  SimParams p;
  p.spacing = 0.02;
  expectHydrostatic(settle(p, sluice::sim::Lattice::SimpleCubic, 3, 1.0),
                    "3D: cubic spline, Tait, symplectic, artificial");
}

}  // namespace
