// One WCSPH solver instantiation (dimension SLUICE_WCSPH_DIM, kernel SLUICE_WCSPH_KERNEL), for
// the all-units ASan + UBSan tree. The main build instantiates every kernel of a dimension in
// one translation unit (sim/wcsph_2d.cpp, sim/wcsph_3d.cpp); here each (dimension, kernel) is
// its own, so that only the kernel the unit tests run for long (the default, CubicSpline) pays
// for -O1 under UBSan and the others compile at -O0 (docs/robustness.md). wcsph_factory.cpp
// dispatches to them as sim/wcsph_2d.cpp and sim/wcsph_3d.cpp do.
#include "sim/kernels.h"
#include "sim/wcsph_solver.h"
#include "wcsph_split.h"

namespace sluice::sanitize {

template <int Dim, class Kernel>
std::unique_ptr<sim::Simulation> createWcsph(const sim::SimParams& params) {
  return std::make_unique<sim::WcsphSolver<Dim, Kernel>>(params);
}

template std::unique_ptr<sim::Simulation>
createWcsph<SLUICE_WCSPH_DIM, sim::SLUICE_WCSPH_KERNEL<SLUICE_WCSPH_DIM>>(const sim::SimParams&);

}  // namespace sluice::sanitize
