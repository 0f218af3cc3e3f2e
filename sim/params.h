#pragma once
/// @file
/// Simulation parameters: the physics part of a scene, in SI units, with defaults.
/// The scene loader (app/) fills this struct; validate() is the second line of defence and
/// returns every problem at once, each prefixed with the scene-format JSON path of the field.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/boundary.h"
#include "sim/frame.h"

namespace sluice::sim {

/// Smoothing kernel (kernels.h); scene key /solver/kernel.
enum class KernelType { CubicSpline, Wendland, Gaussian, Quadratic };
/// Equation of state (eos.h); scene key /solver/eos.
enum class EquationOfState { Tait, Linear };
/// Time integrator (integrators.h); scene key /solver/integrator.
enum class Integrator { Symplectic, PredictorCorrector, Verlet, Beeman };
/// Viscosity model; scene key /solver/viscosity/type. LaminarSps is the laminar term plus the
/// sub-particle-scale turbulence stress of Dalrymple & Rogers (2006); Xsph is DFSPH only.
enum class ViscosityType { None, Artificial, Laminar, LaminarSps, Xsph };
/// Discrete form of the laminar viscous term; scene key /solver/viscosity/form (docs/solver.md).
/// LoShao (Lo & Shao 2002, DualSPHysics) and Morris (Morris et al. 1997) act along v_ab;
/// Monaghan (2005) acts along r_ab, a central pair force that conserves angular momentum.
enum class LaminarForm { LoShao, Morris, Monaghan };
/// Form of the delta-SPH density diffusion term; scene key /solver/density_diffusion/form.
enum class DensityDiffusion { MolteniColagrossi, Fourtakas };
/// Density filter applied every densityFilterEvery steps; scene key /solver/density_filter/type.
enum class DensityFilter { None, Shepard, Mls };
/// Particle shifting (docs/solver.md); scene key /solver/particle_shifting/type. Both move each
/// fluid particle by dr = -A h U dt grad C after a step (grad C with Monaghan's tensile term):
/// Skillen et al. (2013) take U = |u_a|, the particle's own speed; Sun et al. (2017, delta+-SPH)
/// take U = the largest fluid speed, so slow regions (stagnation points) are shifted too.
enum class ParticleShifting { None, Skillen, Sun };
/// Pressure solver; scene key /solver/method.
enum class SolverMethod { Wcsph, Dfsph };

/// Options of the divergence-free SPH solver (Bender & Koschier 2015, 2017); scene keys
/// /solver/dfsph/*. Errors are fractions of the rest density.
struct DfsphParams {
  double maxDensityError = 5.0e-4;     ///< bound on the average compression (0.05 %)
  double maxDivergenceError = 1.0e-3;  ///< bound on the average dt * (Drho/Dt) / rho0 (0.1 %)
  int minIterations = 2;               ///< density solve: iterations at least
  int maxIterations = 100;             ///< density solve: iterations at most
  int maxDivergenceIterations = 100;   ///< divergence solve: iterations at most
  bool divergenceSolve = true;         ///< run the divergence-free solve after each step
  bool warmStart = true;               ///< start both solves from the last step's pressures
  double maxTimeStep = 0.005;          ///< s, upper bound of the adaptive step
};

/// Initial particle lattice of a fluid block; scene key /fluid/*/lattice.
enum class Lattice {
  SimpleCubic,      ///< one particle per cube of side dp
  BodyCentredCubic  ///< cubes of side 2^(1/d) dp with a particle at a corner and at the centre
};

/// A block of fluid particles filling the box [min, max] on a lattice. Each axis holds a whole
/// number of lattice cells (the nearest to extent / cell side, at least one), stretched to fill
/// the extent exactly, and every particle has mass rho0 * volume / count, so that the block's
/// mass is rho0 times its volume.
struct FluidBlock {
  Box box;                                             ///< m
  Eigen::Vector3d velocity = Eigen::Vector3d::Zero();  ///< m/s, initial velocity
  Lattice lattice = Lattice::SimpleCubic;
  /// m/s; > 0 adds the Taylor-Green vortex of this speed U to the initial state (velocity and
  /// pressure, docs/solver.md). Needs x and y periodic with equal periods, the block filling both.
  double taylorGreenSpeed = 0.0;
};

struct SimParams {
  int dimension = 3;                                    ///< 2 or 3
  Eigen::Vector3d gravity{0.0, -9.81, 0.0};             ///< m/s^2 (y is up)
  Eigen::Vector3d bodyForce = Eigen::Vector3d::Zero();  ///< m/s^2, constant, added to gravity
  Box container;                                        ///< m, interior of the tank (open top)
  bool lid = false;  ///< a top wall of boundary particles at container.max.y (closed channel)
  /// Periodic axes (x, y, z): no walls there; the container's extent is the period.
  std::array<bool, 3> periodic{false, false, false};
  std::vector<FluidBlock> fluid;   ///< at least one block
  double spacing = 0.02;           ///< m, particle spacing dp
  double smoothingRatio = 1.3;     ///< h / dp (dimensionless)
  double restDensity = 1000.0;     ///< kg/m^3
  double soundSpeed = 0.0;         ///< m/s; 0: soundSpeedFactor * sqrt(2 g H)
  double soundSpeedFactor = 10.0;  ///< c0 / sqrt(2 g H), H = highest fluid top above the floor
  /// Courant number (dimensionless); DFSPH: dt = cfl dp / max |v|. The default 0.4 with Beeman
  /// is at most 0.4 of Beeman's stable limit on the stress cases (docs/validation.md, "The
  /// defaults and the Pareto front")
  double cfl = 0.4;
  SolverMethod method = SolverMethod::Wcsph;
  DfsphParams dfsph;
  KernelType kernel = KernelType::CubicSpline;
  EquationOfState eos = EquationOfState::Tait;
  double taitGamma = 7.0;  ///< Tait exponent (dimensionless)
  /// Pa, constant added to the pressure in the momentum equation only (a uniform pressure exerts
  /// no force, but with SPH's symmetric gradient it keeps particles ordered where the pressure
  /// would turn negative: the tensile instability); 0: off.
  double backgroundPressure = 0.0;
  Integrator integrator = Integrator::Beeman;
  int verletEulerEvery = 40;  ///< Verlet: an Euler step every N steps (SPHysics uses 40)
  ViscosityType viscosity = ViscosityType::Artificial;
  double alpha = 0.01;               ///< artificial viscosity alpha
  double beta = 0.0;                 ///< artificial viscosity beta
  double laminarViscosity = 1.0e-6;  ///< m^2/s, kinematic viscosity nu0 of the laminar model
  LaminarForm laminarForm = LaminarForm::LoShao;  ///< /solver/viscosity/form (WCSPH laminar)
  double xsphEpsilon = 0.01;                      ///< XSPH velocity smoothing coefficient (DFSPH)
  double spsSmagorinsky = 0.12;   ///< SPS Smagorinsky constant Cs (Dalrymple & Rogers 2006)
  double spsBlin = 0.0066;        ///< SPS Blin constant CI (Dalrymple & Rogers 2006)
  double densityDiffusion = 0.0;  ///< delta of delta-SPH; 0: off
  DensityDiffusion densityDiffusionForm = DensityDiffusion::MolteniColagrossi;
  DensityFilter densityFilter = DensityFilter::None;
  int densityFilterEvery = 30;    ///< steps between two density filter passes
  bool kernelCorrection = false;  ///< Bonet & Lok (1999) kernel gradient correction
  ParticleShifting shifting = ParticleShifting::None;  ///< /solver/particle_shifting/type
  /// A of the shift dr = -A h U dt grad C (dimensionless); 0: the form's default (Skillen 2,
  /// Sun 4, i.e. Sun's CFL Ma (2h)^2 with CFL = c0 dt / h and Ma = U / c0)
  double shiftingCoefficient = 0.0;
  /// Free-surface threshold on div r = -sum_b V_b r_ab . grad_a W_ab (Dim inside the fluid,
  /// lower at a free surface): particles below it are not shifted; 0: no detection (confined
  /// or periodic flows)
  double shiftingFreeSurface = 0.0;
  int boundaryLayers = 3;  ///< layers of boundary particles (walls and obstacles)
  BoundaryType boundaryType = BoundaryType::Dynamic;  ///< /solver/boundary_type
  /// m^2/s^2, D of the repulsive force (Monaghan 1994); 0: 5 g H (H = highest fluid top above
  /// the floor), or c0^2 / 100 when that is larger (zero gravity)
  double repulsiveStrength = 0.0;
  std::vector<Obstacle> obstacles;  ///< solid bodies inside the container, /obstacles
  double endTime = 1.0;             ///< s
  int threads = 0;                  ///< 0: all cores
  /// Compute the accelerations of the boundary particles (the fluid's force on the walls) in
  /// every force evaluation, for wall-force probes (probes.h). Off: the boundary loop computes
  /// densities only, at no extra cost.
  bool boundaryForces = false;

  /// Perturbed start (stress tests, not a scene key): each fluid particle starts displaced by a
  /// uniform random offset in [-j dp, j dp] per axis, j = positionJitter (dimensionless).
  double positionJitter = 0.0;
  std::uint64_t jitterSeed = 1;  ///< seed of the jitter (std::mt19937_64): runs are reproducible

  /// Every problem found, as "<json path>: <what is wrong>". Empty when valid.
  std::vector<std::string> validate() const;
};

}  // namespace sluice::sim
