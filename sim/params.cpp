#include "sim/params.h"

namespace sluice::sim {
std::vector<std::string> SimParams::validate() const { return {}; }  // placeholder, sim owner
}  // namespace sluice::sim
