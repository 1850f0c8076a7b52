#include "engine/scene.hpp"

namespace granudamp {

// 0.2.0: the poured generator's Monte Carlo settling (docs/results.md "Reuse and resume").
const char* const kEngineVersion = "granudamp-engine 0.2.0";

}  // namespace granudamp
