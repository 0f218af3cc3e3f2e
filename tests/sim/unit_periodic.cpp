// Periodic boundaries, the constant body force and the initial lattices, through the solver:
// flows with exact answers that only a correct seam, force and lattice can reproduce.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "common/errors.h"
#include "sim/simulation.h"

namespace {

using sluice::sim::Box;
using sluice::sim::FluidBlock;
using sluice::sim::SimParams;
using sluice::sim::Simulation;

/// A fully periodic unit box of water at rest, no gravity, laminar viscosity.
SimParams periodicBox(int dim, int perSide) {
  SimParams p;
  p.dimension = dim;
  p.gravity = Eigen::Vector3d::Zero();
  p.container = Box{{0, 0, 0}, {1, 1, dim == 3 ? 1.0 : 0.0}};
  p.periodic = {true, true, dim == 3};
  FluidBlock block;
  block.box = p.container;
  p.fluid = {block};
  p.spacing = 1.0 / perSide;
  p.soundSpeed = 10.0;
  p.viscosity = sluice::sim::ViscosityType::Laminar;
  p.laminarViscosity = 0.01;
  return p;
}

bool mentions(const std::vector<std::string>& errors, const std::string& what) {
  for (const auto& e : errors) {
    if (e.find(what) != std::string::npos) return true;
  }
  return false;
}

TEST(Periodic, UniformFlowCrossesEverySeamUnchanged) {
  // A perfect lattice moving uniformly through a periodic box: every pair has v_ab = 0 and the
  // same neighbourhood on either side of a seam, so velocity and density stay exactly constant
  // while every particle crosses both seams (0.7 and 0.4 periods per second for 2 s).
  for (int dim : {2, 3}) {
    SimParams p = periodicBox(dim, dim == 2 ? 40 : 12);
    p.fluid[0].velocity = Eigen::Vector3d(0.7, -0.4, dim == 3 ? 0.3 : 0.0);
    const auto sim = Simulation::create(p);
    EXPECT_EQ(sim->stats().boundaryParticles, 0u) << "no walls on periodic axes";
    const auto start = sim->frame();
    sim->advanceTo(dim == 2 ? 2.0 : 0.5);
    const auto f = sim->frame();
    ASSERT_EQ(f.size(), start.size());
    EXPECT_EQ(sim->stats().removedParticles, 0u);
    for (std::size_t i = 0; i < f.size(); ++i) {
      ASSERT_EQ(f.velocities[i], start.velocities[i]) << "dim " << dim << ", particle " << i;
      ASSERT_EQ(f.densities[i], start.densities[i]) << "dim " << dim << ", particle " << i;
      for (int d = 0; d < dim; ++d) {
        ASSERT_GE(f.positions[i][d], 0.0f) << "wrapped into [min, max)";
        ASSERT_LT(f.positions[i][d], 1.0f) << "wrapped into [min, max)";
      }
    }
  }
}

TEST(Periodic, ShearWaveDecaysAtTheViscousRate) {
  // u = sin(2 pi y) in a periodic box decays as exp(-nu k^2 t) (no pressure, no advection);
  // the wave's profile crosses the y seam, so a wrong image would show at once. Measured:
  // 0.1 % at t = 1 s (kh = 0.16); tolerance 1 %.
  SimParams p = periodicBox(2, 50);
  const auto sim = Simulation::create(p);
  const auto start = sim->frame();
  const double k = 2.0 * std::numbers::pi;
  for (std::size_t i = 0; i < start.size(); ++i)
    sim->setFluidVelocity(i, Eigen::Vector3d(std::sin(k * start.positions[i].y()), 0, 0));
  sim->advanceTo(1.0);
  const auto f = sim->frame();
  double num = 0, den = 0, cross = 0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const double s = std::sin(k * f.positions[i].y());
    num += f.velocities[i].x() * s;
    den += s * s;
    cross = std::max(cross, std::abs(static_cast<double>(f.velocities[i].y())));
  }
  const double exact = std::exp(-p.laminarViscosity * k * k * 1.0);
  EXPECT_NEAR(num / den, exact, 0.01 * exact);
  EXPECT_LT(cross, 0.01) << "no flow across the shear";
}

TEST(Periodic, BodyForceAcceleratesUniformly) {
  // Without walls nothing resists a constant body force: u = F t exactly, everywhere.
  SimParams p = periodicBox(2, 20);
  p.bodyForce = Eigen::Vector3d(0.3, -0.1, 0.0);
  const auto sim = Simulation::create(p);
  sim->advanceTo(0.5);
  for (const auto& v : sim->frame().velocities) {
    ASSERT_NEAR(v.x(), 0.15, 1e-5);
    ASSERT_NEAR(v.y(), -0.05, 1e-5);
  }
}

TEST(Periodic, ChannelWallsAndLid) {
  // Periodic in x, floor and lid in y: 3 layers each, 12 columns, no side walls.
  SimParams p;
  p.dimension = 2;
  p.gravity = Eigen::Vector3d::Zero();
  p.soundSpeed = 1.0;
  p.spacing = 0.01;
  p.container = Box{{0, 0, 0}, {0.12, 0.1, 0}};
  p.periodic = {true, false, false};
  p.fluid = {{Box{{0, 0, 0}, {0.12, 0.1, 0}}, Eigen::Vector3d::Zero()}};
  EXPECT_EQ(Simulation::create(p)->stats().boundaryParticles, 3u * 12u);
  p.lid = true;
  EXPECT_EQ(Simulation::create(p)->stats().boundaryParticles, 6u * 12u);
  p.periodic = {false, false, false};
  EXPECT_EQ(Simulation::create(p)->stats().boundaryParticles, 18u * 16u - 10u * 12u);
}

TEST(Periodic, ParametersAreChecked) {
  SimParams p = periodicBox(2, 20);
  EXPECT_TRUE(p.validate().empty());
  p.periodic[2] = true;
  EXPECT_TRUE(mentions(p.validate(), "/container/periodic: axis z in 2D"));
  p = periodicBox(2, 20);
  p.container.max.x() = 0.3;  // < 3 supports of 2 * 1.3 * 0.05 m
  p.fluid[0].box.max.x() = 0.3;
  EXPECT_TRUE(mentions(p.validate(), "/container/periodic: the period along x"));
  EXPECT_THROW(Simulation::create(p), sluice::InputError);
  p = periodicBox(2, 20);
  p.fluid[0].taylorGreenSpeed = 1.0;
  EXPECT_TRUE(p.validate().empty());
  p.periodic[1] = false;
  EXPECT_TRUE(mentions(p.validate(), "/fluid/0/taylor_green_speed"));
  p = periodicBox(2, 20);
  p.fluid[0].taylorGreenSpeed = 1.0;
  p.fluid[0].box.max.y() = 0.5;
  EXPECT_TRUE(mentions(p.validate(), "fill the container"));
  p = periodicBox(2, 20);
  p.bodyForce.x() = std::nan("");
  EXPECT_TRUE(mentions(p.validate(), "/physics/body_force"));
  p = periodicBox(2, 20);
  p.backgroundPressure = -1.0;
  EXPECT_TRUE(mentions(p.validate(), "/physics/background_pressure"));
}

TEST(Lattice, BodyCentredCubicCountAndSpacing) {
  for (int dim : {2, 3}) {
    SimParams p;
    p.dimension = dim;
    p.spacing = 0.02;
    p.container = Box{{0, 0, 0}, {1, 1, dim == 3 ? 1.0 : 0.0}};
    const double side = p.spacing * std::pow(2.0, 1.0 / dim);
    // 12 cells of the bcc side per axis: a block whose extents are whole cells.
    const double extent = 12 * side;
    p.fluid = {
        {Box{{0, 0, 0}, {extent, extent, dim == 3 ? extent : 0.0}}, Eigen::Vector3d::Zero()}};
    p.fluid[0].lattice = sluice::sim::Lattice::BodyCentredCubic;
    const auto sim = Simulation::create(p);
    const auto f = sim->frame();
    const std::size_t cells = dim == 2 ? 144u : 1728u;
    ASSERT_EQ(f.size(), 2 * cells) << "two particles per cell";
    // Volume per particle dp^d: the nearest neighbour of the 2D centred square lattice is dp
    // away, of the 3D bcc lattice sqrt(3)/2 a = 1.09 dp.
    double nearest = 1e9;
    for (std::size_t i = 1; i < f.size(); ++i)
      nearest = std::min(nearest, static_cast<double>((f.positions[i] - f.positions[0]).norm()));
    EXPECT_NEAR(nearest, dim == 2 ? p.spacing : std::sqrt(3.0) / 2.0 * side, 1e-6) << dim;
    // The mass (rho0 dp^d for whole cells) is checked through the hydrostatic pressure of a
    // settled bcc column in validation_hydrostatic.
  }
}

TEST(Lattice, BlocksAreFilledEdgeToEdge) {
  // A 0.25 x 0.5 m block at dp = 0.02 m: 12.5 columns round to 13 stretched ones, filling the
  // block edge to edge on either lattice.
  for (auto lattice : {sluice::sim::Lattice::SimpleCubic, sluice::sim::Lattice::BodyCentredCubic}) {
    SimParams p;
    p.dimension = 2;
    p.spacing = 0.02;
    p.container = Box{{0, 0, 0}, {0.25, 0.6, 0}};
    p.fluid = {{Box{{0, 0, 0}, {0.25, 0.5, 0}}, Eigen::Vector3d::Zero()}};
    p.fluid[0].lattice = lattice;
    const auto sim = Simulation::create(p);
    const auto f = sim->frame();
    double maxX = 0, minX = 1;
    for (const auto& x : f.positions) {
      maxX = std::max(maxX, static_cast<double>(x.x()));
      minX = std::min(minX, static_cast<double>(x.x()));
    }
    // Symmetric in the block: the lattice fills it edge to edge.
    EXPECT_NEAR(minX, 0.25 - maxX, 1e-6);
    if (lattice == sluice::sim::Lattice::SimpleCubic) {
      EXPECT_EQ(f.size(), 13u * 25u);
    }
  }
}

}  // namespace
