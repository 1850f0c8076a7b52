#pragma once
// What optimisation.cpp (descriptions) and optimisation_run.cpp (the run) share. Not for
// use outside sweeper/.
#include <set>
#include <string>

#include "engine/io/scene_json.hpp"
#include "sweeper/optimise/optimisation.hpp"

namespace granudamp::sweeper {

// Every scalar name a damper's result.json can have ("damping_effect_dB",
// "energy.dissipated_friction_J", ...): what an objective or a constraint may name.
const std::set<std::string>& result_quantities();
// NLopt algorithms that take inequality constraints themselves; the others get the
// penalty of docs/optimise.md.
bool supports_inequality_constraints(const std::string& algorithm);
// The override that sets `variable` to `value` (number_override: integral values as
// integers).
io::Override design_override(const DesignVariable& variable, double value);
// The middle of the bounds: arithmetic for linear scale, geometric for log.
double middle(const DesignVariable& variable);

}  // namespace granudamp::sweeper
