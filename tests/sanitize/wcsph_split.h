#pragma once
// The per-(dimension, kernel) WCSPH factories of the all-units ASan + UBSan tree: declared
// here, each explicitly instantiated in its own translation unit (wcsph_kernel.cpp).
#include <memory>

#include "sim/simulation.h"

namespace sluice::sanitize {

template <int Dim, class Kernel>
std::unique_ptr<sim::Simulation> createWcsph(const sim::SimParams& params);

}  // namespace sluice::sanitize
