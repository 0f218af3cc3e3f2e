#include "sim/simulation.h"

#include "common/errors.h"
#include "sim/dfsph_solver.h"
#include "sim/kernels.h"
#include "sim/wcsph_solver.h"

namespace sluice::sim {

std::unique_ptr<Simulation> Simulation::create(const SimParams& params) {
  const std::vector<std::string> errors = params.validate();
  if (!errors.empty()) throw InputError(errors);
  if (params.method == SolverMethod::Dfsph) return createDfsphSimulation(params);
  // The one place where dimension and kernel become template parameters.
  if (params.dimension == 2) {
    switch (params.kernel) {
      case KernelType::CubicSpline:
        return std::make_unique<WcsphSolver<2, CubicSplineKernel<2>>>(params);
      case KernelType::Wendland:
        return std::make_unique<WcsphSolver<2, WendlandC2Kernel<2>>>(params);
      case KernelType::Gaussian:
        return std::make_unique<WcsphSolver<2, GaussianKernel<2>>>(params);
      case KernelType::Quadratic:
        return std::make_unique<WcsphSolver<2, QuadraticKernel<2>>>(params);
    }
  } else {
    switch (params.kernel) {
      case KernelType::CubicSpline:
        return std::make_unique<WcsphSolver<3, CubicSplineKernel<3>>>(params);
      case KernelType::Wendland:
        return std::make_unique<WcsphSolver<3, WendlandC2Kernel<3>>>(params);
      case KernelType::Gaussian:
        return std::make_unique<WcsphSolver<3, GaussianKernel<3>>>(params);
      case KernelType::Quadratic:
        return std::make_unique<WcsphSolver<3, QuadraticKernel<3>>>(params);
    }
  }
  throw InputError("/solver/kernel: unknown kernel");
}

}  // namespace sluice::sim
