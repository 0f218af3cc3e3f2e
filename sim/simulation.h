#pragma once
/// @file
/// The public face of the SPH solver. Dimension and kernel are template parameters inside the
/// implementation; create() picks the instantiation once, from the parameters.

#include <algorithm>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "common/errors.h"
#include "sim/frame.h"
#include "sim/params.h"
#include "sim/state.h"

namespace sluice::sim {

/// Iterations and errors of one kind of DFSPH pressure solve (density or divergence).
struct PressureSolveStats {
  std::uint64_t solves = 0;
  std::uint64_t iterationsTotal = 0;
  int iterationsMax = 0;
  std::uint64_t unconverged = 0;  ///< solves that stopped at the iteration limit above the bound
  double errorSum = 0.0;          ///< sum over solves of the final average error
  double errorMax = 0.0;          ///< max over solves of the final average error
  double residualMax = 0.0;       ///< max over solves and particles of the final error
  /// Per step, the first kSeriesLimit steps only (run.json keeps small runs whole).
  std::vector<std::uint16_t> iterations;
  std::vector<float> errors;  ///< final average error per step
  static constexpr std::size_t kSeriesLimit = 20000;

  void add(int iters, double averageError, double maxResidual, bool converged) {
    ++solves;
    iterationsTotal += static_cast<std::uint64_t>(iters);
    iterationsMax = std::max(iterationsMax, iters);
    unconverged += converged ? 0 : 1;
    errorSum += averageError;
    errorMax = std::max(errorMax, averageError);
    residualMax = std::max(residualMax, maxResidual);
    if (iterations.size() < kSeriesLimit) {
      iterations.push_back(static_cast<std::uint16_t>(std::min(iters, 65535)));
      errors.push_back(static_cast<float>(averageError));
    }
  }
  double iterationsMean() const {
    return solves ? static_cast<double>(iterationsTotal) / static_cast<double>(solves) : 0.0;
  }
  double errorMean() const { return solves ? errorSum / static_cast<double>(solves) : 0.0; }
};

/// What the DFSPH solver reports beyond SimStats (empty for the weakly compressible solver).
struct DfsphStats {
  bool active = false;
  double maxDensityError = 0.0;  ///< the configured bounds, copied for the report
  double maxDivergenceError = 0.0;
  PressureSolveStats density;     ///< constant-density solve, error = mean compression
  PressureSolveStats divergence;  ///< divergence-free solve, error = mean dt Drho/Dt / rho0
};

/// Running statistics of a simulation, reported into run.json.
struct SimStats {
  std::size_t fluidParticles = 0;
  std::size_t boundaryParticles = 0;
  std::size_t removedParticles = 0;  ///< fluid particles that left the domain (removed)
  std::uint64_t steps = 0;
  double time = 0.0;                  ///< s, simulated
  double lastTimeStep = 0.0;          ///< s
  double minTimeStep = 0.0;           ///< s
  double maxDensityDeviation = 0.0;   ///< max over steps and fluid particles of |rho/rho0-1|
  double meanDensityDeviation = 0.0;  ///< mean over fluid particles, averaged over steps
  std::map<std::string, double> stageSeconds;  ///< wall seconds per solver stage
  /// DFSPH only. There, the density deviations above are the compression max(rho/rho0 - 1, 0)
  /// of the summation density after each step (summation falls short at a free surface).
  DfsphStats dfsph;
};

/// The force of the fluid on the boundary particles inside a box (a wall-force probe).
struct BoundaryForce {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();  ///< N (2D: N/m); z = 0 in 2D
  std::size_t particles = 0;                        ///< boundary particles inside the box
};

class Simulation {
 public:
  virtual ~Simulation() = default;

  /// Builds particles and boundaries. Throws InputError when params.validate() fails.
  static std::unique_ptr<Simulation> create(const SimParams& params);

  /// Steps until the simulated time reaches t (the last step is shortened to land on t).
  /// Throws NumericalError (naming step, time, particle and quantity) on non-finite state.
  virtual void advanceTo(double t) = 0;

  /// Snapshot of the fluid particles now.
  virtual ParticleFrame frame() const = 0;

  virtual const SimStats& stats() const = 0;

  /// The time step the solver would take now (CFL, force and viscous conditions), s.
  virtual double estimateTimeStep() const = 0;

  /// Speed of sound used by the equation of state, m/s.
  virtual double soundSpeed() const = 0;

  /// One time step of the size estimateTimeStep() would give at the start of the step.
  /// Throws NumericalError like advanceTo().
  virtual void step() = 0;

  /// The fluid as it was after the last step that passed the finiteness and blow-up checks.
  /// The state is only committed when a step passes them, so after a NumericalError this is the
  /// state just before the failing step (for app/ to write to disk).
  virtual ParticleFrame lastGoodFrame() const = 0;

  /// Sum over the boundary particles inside `region` of mass times acceleration, the
  /// acceleration being the pressure and viscous terms of the momentum equation from the fluid
  /// neighbours (no gravity) at the last force evaluation of the last step. Needs
  /// SimParams::boundaryForces; throws Error when the solver was created without it or does not
  /// compute boundary accelerations.
  virtual BoundaryForce boundaryForce(const Box& region) const {
    (void)region;
    throw Error("this solver does not compute boundary-particle accelerations");
  }

  /// Smoothing length h, m (support radius 2h).
  virtual double smoothingLength() const = 0;

  /// Bytes held by particle state, neighbour lists and step scratch arrays.
  virtual std::size_t memoryBytes() const = 0;

  /// Everything needed to continue this run bit for bit: every particle array in its internal
  /// order (the pair sums depend on it), the integrators' history, time, step count, last time
  /// step and counters. There is no random state. app/ writes it as a checkpoint.
  /// A solver that does not implement it throws Error (checkpoints and --resume then fail with
  /// that message; test doubles need not implement it).
  virtual SolverState saveState() const { throw Error("this solver cannot save its state"); }

  /// Replaces the state by one that saveState() returned for the same parameters, so that the
  /// following steps are the ones the saving run would have taken. Throws InputError (naming the
  /// mismatch) when the state does not fit these parameters: another dimension, integrator,
  /// boundary or particle count, or a missing or malformed array.
  virtual void restoreState(const SolverState& state) {
    (void)state;
    throw Error("this solver cannot restore a state");
  }

  /// Test and debugging hook: sets the velocity of fluid particle `index` (the index in
  /// frame() order). Lets tests inject a non-finite state. Throws InputError on a bad index.
  virtual void setFluidVelocity(std::size_t index, const Eigen::Vector3d& velocity) = 0;
};

}  // namespace sluice::sim
