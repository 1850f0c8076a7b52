#pragma once
// What a scene, sweep or optimisation will cost before anything runs (`granudamp plan`,
// POST /v1/sweeps?dry_run=true; docs/accuracy.md "The planner"): per job the settings
// (the accuracy planner's choice where the scene sets numerics.accuracy_dB), the promised
// error and the predicted CPU time from the cost model; and the total.
#include <cstdint>
#include <filesystem>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/accuracy_plan.hpp"
#include "results/store.hpp"
#include "sweeper/design_curves/fast_path.hpp"
#include "sweeper/optimise/rung_plan.hpp"
#include "sweeper/sweeps/sweep.hpp"

namespace granudamp::sweeper {

struct JobEstimate {
  int index = 0;
  bool closed_form = false;  // no granules: answered without DEM, costs nothing
  bool design_curve = false;  // answered from the sweep's design map: no DEM, costs nothing
  AccuracyPlan plan;         // planned = false: the scene's own settings
  // With allow_bed_changes: the cheapest bed shortcut meeting the target, if cheaper.
  std::optional<AccuracyPlan> bed_shortcut;
};

struct Estimate {
  std::string kind;  // "scene", "sweep" or "optimisation"
  std::string name;
  std::vector<JobEstimate> jobs;  // a sweep's jobs; an optimisation's base job
  int job_count = 0;              // jobs that will run (an optimisation: at most)
  double total_cpu_s = 0;
  std::optional<double> largest_promised_error_dB;  // over planned jobs
  int unplanned_jobs = 0;                           // damper jobs without numerics.accuracy_dB
  std::vector<RungPlan> rungs;                      // an optimisation's, in the order run
  int workers = 1;  // what the wall times of an optimisation's rungs are for (rung_wall_s)
  std::string note;
  std::vector<DesignMapOffer> design_map_offers;  // a sweep's, where a store was looked in
};

// Reads a scene, sweep or optimisation file (told apart by its fields: "kind" is a scene,
// "objective" an optimisation, else a sweep) and estimates it. Errors as their loaders.
Estimate estimate_file(const std::filesystem::path& file, bool allow_bed_changes = false,
                       int workers = 1);
// The same for a checked sweep (the HTTP API's dry run).
Estimate estimate_sweep(const Sweep& sweep, bool allow_bed_changes = false);
struct Optimisation;
// The same for a checked optimisation: the base job at its top fidelity, and the plan per
// rung with wall times on `workers` workers (POST /v1/optimisations?dry_run=true).
Estimate estimate_optimisation(const Optimisation& optimisation, bool allow_bed_changes = false,
                               int workers = 1);

// The stored maps of `store` that answer every job of `sweep` (a DEM sweep whose axes are
// only of the link and the excitation, whose bed a map characterised and whose points lie
// inside it), each with its measured error, into `estimate.design_map_offers`: the
// accuracy planner's offer of the fast path (docs/design-curves.md "The fast path").
// Nothing for a sweep that has a design map already or sweeps anything else.
void add_design_map_offers(Estimate& estimate, results::Store& store, const Sweep& sweep);

nlohmann::json estimate_json(const Estimate& estimate);
// For a damper scene with numerics.accuracy_dB (already planned by the loader): the plan
// as result["accuracy_plan"] (setting, target_dB, promised_error_dB, time_step_s, ...), so
// that result.json and the store's result scalars carry the promise. Else nothing.
void add_accuracy_plan(nlohmann::json& result, const Scene& scene);
std::string estimate_text(const Estimate& estimate);

}  // namespace granudamp::sweeper
