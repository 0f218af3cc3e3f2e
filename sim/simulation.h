#pragma once
/// @file
/// The public face of the SPH solver. Dimension and kernel are template parameters inside the
/// implementation; create() picks the instantiation once, from the parameters.

#include <cstdint>
#include <map>
#include <memory>
#include <string>

#include "sim/frame.h"
#include "sim/params.h"

namespace sluice::sim {

/// Running statistics of a simulation, reported into run.json.
struct SimStats {
  std::size_t fluidParticles = 0;
  std::size_t boundaryParticles = 0;
  std::size_t removedParticles = 0;       ///< fluid particles that left the domain (removed)
  std::uint64_t steps = 0;
  double time = 0.0;                      ///< s, simulated
  double lastTimeStep = 0.0;              ///< s
  double minTimeStep = 0.0;               ///< s
  double maxDensityDeviation = 0.0;       ///< max over steps and fluid particles of |rho/rho0-1|
  double meanDensityDeviation = 0.0;      ///< mean over fluid particles, averaged over steps
  std::map<std::string, double> stageSeconds;  ///< wall seconds per solver stage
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
};

}  // namespace sluice::sim
