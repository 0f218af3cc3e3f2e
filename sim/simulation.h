#pragma once
/// @file
/// The public face of the SPH solver. Dimension and kernel are template parameters inside the
/// implementation; create() picks the instantiation once, from the parameters.

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "common/errors.h"
#include "sim/frame.h"
#include "sim/params.h"

namespace sluice::sim {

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

  /// Test and debugging hook: sets the velocity of fluid particle `index` (the index in
  /// frame() order). Lets tests inject a non-finite state. Throws InputError on a bad index.
  virtual void setFluidVelocity(std::size_t index, const Eigen::Vector3d& velocity) = 0;
};

}  // namespace sluice::sim
