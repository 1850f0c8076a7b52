#pragma once
// Pieces of sweep and optimisation descriptions that the sweep, optimisation and API
// tests share.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace granudamp::testing {

// The `set` that makes quick.json a tiny DEM damper: four 6 mm granules, a short settle
// and `duration_s` of excitation (about 0.6 s of wall time per 0.01 s simulated).
inline nlohmann::json tiny_dem_set(double duration_s) {
  return {{"granules.count", 4},
          {"numerics.duration_s", duration_s},
          {"numerics.settle_max_s", 0.005},
          {"numerics.steady_state_cycles", 2}};
}

// An inline damper scene whose granules come from `packing`, which is read only when a
// job runs (the checks before queueing do not open it).
inline nlohmann::json packing_file_scene(const std::filesystem::path& packing) {
  return {{"kind", "damper"},
          {"excitation", {{"acceleration_m_s2", 1}}},
          {"granules", {{"packing_file", packing.string()}, {"restitution", 0.04}}},
          {"numerics", {{"duration_s", 0.01}, {"steady_state_cycles", 2}}}};
}

// Zero granules: the engine answers by the closed form at once (no DEM), one job per
// frequency.
inline nlohmann::json zero_granule_sweep(const std::string& name,
                                         const std::vector<double>& frequencies_Hz) {
  return {{"name", name},
          {"scene",
           {{"kind", "damper"},
            {"excitation", {{"acceleration_m_s2", 1.0}}},
            {"granules", {{"count", 0}, {"restitution", 0.5}}}}},
          {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", frequencies_Hz}}}}};
}

// The one job of the checkpoint tests (local workers, serve and Slurm tasks alike): 30
// granules of `quick_scene` (quick.json's document, inline, so that the HTTP API takes
// the same description), settling its whole settle_max_s (the threshold is out of reach)
// and an excitation of about as many steps, a few seconds of one core in all.
inline nlohmann::json checkpointed_job_sweep(const nlohmann::json& quick_scene) {
  return {{"name", "checkpointed"},
          {"scene", quick_scene},
          {"set",
           {{"granules.count", 30},
            {"numerics.settle_max_s", 0.06},
            {"numerics.settle_kinetic_energy_J", 1e-300},
            {"numerics.duration_s", 0.08},
            {"numerics.steady_state_cycles", 4}}},
          {"axes", {{{"path", "excitation.acceleration_m_s2"}, {"values", {2.0}}}}}};
}

}  // namespace granudamp::testing
