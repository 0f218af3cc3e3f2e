// sim/wcsph_2d.cpp and sim/wcsph_3d.cpp for the all-units ASan + UBSan tree: the same dispatch
// on the kernel, to instantiations compiled one per translation unit (wcsph_kernel.cpp). A
// kernel added to KernelType but not here falls through to the InputError, so a test of it
// fails in this tree instead of passing untested.
#include "common/errors.h"
#include "sim/kernels.h"
#include "sim/solver_factory.h"
#include "wcsph_split.h"

namespace sluice::sim {

namespace {

template <int Dim>
std::unique_ptr<Simulation> createWcsphOf(const SimParams& params) {
  using sanitize::createWcsph;
  switch (params.kernel) {
    case KernelType::CubicSpline:
      return createWcsph<Dim, CubicSplineKernel<Dim>>(params);
    case KernelType::Wendland:
      return createWcsph<Dim, WendlandC2Kernel<Dim>>(params);
    case KernelType::Gaussian:
      return createWcsph<Dim, GaussianKernel<Dim>>(params);
    case KernelType::Quadratic:
      return createWcsph<Dim, QuadraticKernel<Dim>>(params);
  }
  throw InputError("/solver/kernel: unknown kernel");
}

}  // namespace

std::unique_ptr<Simulation> createWcsph2d(const SimParams& params) {
  return createWcsphOf<2>(params);
}
std::unique_ptr<Simulation> createWcsph3d(const SimParams& params) {
  return createWcsphOf<3>(params);
}

}  // namespace sluice::sim
