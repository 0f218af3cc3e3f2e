#pragma once
/// @file
/// The divergence-free SPH solver (DFSPH, Bender & Koschier 2015, 2017) behind the Simulation
/// facade: incompressible flow with a constant-density solve and a divergence-free solve per
/// step, boundary particles with the volume-based treatment of Akinci et al. (2012), and a CFL
/// time step (no speed of sound). Formulas and citations are in docs/solver.md; the class itself
/// lives in dfsph_solver.cpp, the one translation unit that instantiates it (compiled for the
/// build machine's CPU, like the weakly compressible solver).

#include <memory>

#include "sim/params.h"
#include "sim/simulation.h"

namespace sluice::sim {

/// The DFSPH instantiation for params.dimension and params.kernel. params must be valid
/// (Simulation::create() validates before calling this).
std::unique_ptr<Simulation> createDfsphSimulation(const SimParams& params);

}  // namespace sluice::sim
