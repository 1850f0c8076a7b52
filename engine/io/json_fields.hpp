#pragma once
// Inside engine/io only: JSON forms that scene files and results share, so that a name is
// spelled in one place.
#include <nlohmann/json.hpp>

#include "engine/scene.hpp"

namespace granudamp::io {

// {"gravity", "friction", "rotation", "rolling_resistance"}: the scene's `effects`
// section, and what a result reports as simulated.
nlohmann::json effects_to_json(const Effects& effects);

}  // namespace granudamp::io
