#pragma once
// Run results as result.json (one JSON object; names as in engine/result.hpp) and the
// damper's time series as series.csv. Neither ever contains NaN or infinity: a
// non-finite number is a granudamp::Error naming the field.
#include <iosfwd>
#include <nlohmann/json_fwd.hpp>
#include <vector>

#include "engine/result.hpp"

namespace granudamp::io {

nlohmann::json result_to_json(const DamperResult& result);
nlohmann::json result_to_json(const ParticleResult& result);

// Header t_s,z1_m,z2_m,floor_force_N,ceiling_force_N,wall_force_N, one row per sample,
// each number the shortest text that reads back to the same double.
void write_series_csv(std::ostream& out, const std::vector<SeriesSample>& series);

}  // namespace granudamp::io
