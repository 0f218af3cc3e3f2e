#include "common/errors.h"
#include "sim/kernels.h"
#include "sim/solver_factory.h"
#include "sim/wcsph_solver.h"

namespace sluice::sim {

std::unique_ptr<Simulation> createWcsph3d(const SimParams& params) {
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
  throw InputError("/solver/kernel: unknown kernel");
}

}  // namespace sluice::sim
