#include "common/errors.h"
#include "sim/kernels.h"
#include "sim/solver_factory.h"
#include "sim/wcsph_solver.h"

namespace sluice::sim {

std::unique_ptr<Simulation> createWcsph2d(const SimParams& params) {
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
  throw InputError("/solver/kernel: unknown kernel");
}

}  // namespace sluice::sim
