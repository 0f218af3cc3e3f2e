#pragma once
/// @file
/// Internal: the factories of the weakly compressible solver, one translation unit per
/// dimension (wcsph_2d.cpp, wcsph_3d.cpp), each instantiating every kernel.

#include <memory>

#include "sim/simulation.h"

namespace sluice::sim {

std::unique_ptr<Simulation> createWcsph2d(const SimParams& params);
std::unique_ptr<Simulation> createWcsph3d(const SimParams& params);

}  // namespace sluice::sim
