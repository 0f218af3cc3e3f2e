#include "sim/simulation.h"

#include "common/errors.h"
#include "sim/dfsph_solver.h"
#include "sim/solver_factory.h"

namespace sluice::sim {

std::unique_ptr<Simulation> Simulation::create(const SimParams& params) {
  const std::vector<std::string> errors = params.validate();
  if (!errors.empty()) throw InputError(errors);
  if (params.method == SolverMethod::Dfsph) return createDfsphSimulation(params);
  // The solver instantiations live in one translation unit per dimension (they compile in
  // parallel); dimension and kernel become template parameters there.
  return params.dimension == 2 ? createWcsph2d(params) : createWcsph3d(params);
}

}  // namespace sluice::sim
