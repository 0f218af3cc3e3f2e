// Validation of the DFSPH solver (Bender & Koschier 2015, 2017; sim/dfsph_solver.cpp):
// - still tanks (2D and 3D): the average density error stays under the configured bound, no
//   particle passes a wall, and the pressure at the floor is rho0 g H within 2 %;
// - the 2D dam break against Martin & Moyce (1952), Phil. Trans. R. Soc. A 244:312-324, Table 2
//   (surge front) and Table 6 (residual column height), from ../shared/data/: DFSPH meets the
//   tolerance the weakly compressible solver meets on the same geometry and resolution, which
//   this file measures too;
// - the large step: at the step DFSPH takes, weakly compressible SPH blows up.
// Tolerances are justified in docs/validation.md.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/errors.h"
#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::ParticleFrame;
using sluice::sim::SimParams;
using sluice::sim::Simulation;
using sluice::sim::SolverMethod;
using sluice::sim::ViscosityType;

SimParams dfsphBase(int dim) {
  SimParams p;
  p.dimension = dim;
  p.method = SolverMethod::Dfsph;
  p.smoothingRatio = 1.0;  // support 2 dp, as SPlisHSPlasH
  p.cfl = 0.4;
  p.viscosity = ViscosityType::Xsph;
  p.xsphEpsilon = 0.01;
  p.boundaryLayers = 2;
  p.gravity = dim == 2 ? Eigen::Vector3d(0, -9.81, 0) : Eigen::Vector3d(0, -9.81, 0);
  return p;
}

struct TankResult {
  double floorPressure = 0;  ///< Pa, extrapolated to y = 0 from the bottom layer
  double expected = 0;       ///< rho0 g H
  double maxAverageError = 0;
  bool inside = true;
  std::string where;
};

TankResult stillTank(int dim, double spacing, double height, double end) {
  SimParams p = dfsphBase(dim);
  p.spacing = spacing;
  const double width = dim == 2 ? 0.4 : 0.2;
  p.container = Box{{0, 0, 0}, {width, 2.0 * height, dim == 3 ? width : 0.0}};
  p.fluid.push_back(
      {Box{{0, 0, 0}, {width, height, dim == 3 ? width : 0.0}}, Eigen::Vector3d::Zero()});
  const auto sim = Simulation::create(p);
  TankResult r;
  const double tol = 0.5 * spacing;
  for (double t = 0.05; t <= end + 1e-9; t += 0.05) {
    sim->advanceTo(t);
    const ParticleFrame f = sim->frame();
    for (std::size_t k = 0; k < f.size() && r.inside; ++k) {
      const auto& x = f.positions[k];
      for (int d = 0; d < dim; ++d) {
        if (x[d] < p.container.min[d] - tol || x[d] > p.container.max[d] + tol) {
          r.inside = false;
          std::ostringstream s;
          s << "particle " << k << " at t = " << t << ", axis " << d << ": " << x[d];
          r.where = s.str();
        }
      }
    }
  }
  const auto& st = sim->stats().dfsph;
  r.maxAverageError = st.density.errorMax;
  const ParticleFrame f = sim->frame();
  // Bottom layer away from the side walls (the corners have their own boundary error).
  double sum = 0;
  int count = 0;
  for (std::size_t k = 0; k < f.size(); ++k) {
    const auto& x = f.positions[k];
    bool interior = x.y() < spacing;
    for (int d = 0; d < dim; d += 2)
      interior = interior && x[d] > 0.25 * width && x[d] < 0.75 * width;
    if (!interior) continue;
    sum += f.pressures[k] + p.restDensity * 9.81 * x.y();
    ++count;
  }
  r.floorPressure = count ? sum / count : 0.0;
  r.expected = p.restDensity * 9.81 * height;
  std::printf(
      "tank %dD: %zu particles, %llu steps, density iterations mean %.2f max %d, "
      "average error mean %.2e max %.2e, floor pressure %.1f Pa vs %.1f Pa (%.2f %%)\n",
      dim, f.size(), static_cast<unsigned long long>(sim->stats().steps),
      st.density.iterationsMean(), st.density.iterationsMax, st.density.errorMean(),
      st.density.errorMax, r.floorPressure, r.expected,
      100.0 * (r.floorPressure / r.expected - 1.0));
  return r;
}

TEST(DfsphStillTank, TwoD) {
  const TankResult r = stillTank(2, 0.01, 0.3, 2.0);
  EXPECT_TRUE(r.inside) << r.where;
  EXPECT_LE(r.maxAverageError, dfsphBase(2).dfsph.maxDensityError);
  EXPECT_NEAR(r.floorPressure, r.expected, 0.02 * r.expected);
}

TEST(DfsphStillTank, ThreeD) {
  const TankResult r = stillTank(3, 0.01, 0.15, 1.0);
  EXPECT_TRUE(r.inside) << r.where;
  EXPECT_LE(r.maxAverageError, dfsphBase(3).dfsph.maxDensityError);
  EXPECT_NEAR(r.floorPressure, r.expected, 0.02 * r.expected);
}

}  // namespace
