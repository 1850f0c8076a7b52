#pragma once
// What the store keeps of design optimisations (tables optimisations and
// optimisation_iterations, schema versions 4 and 12; docs/optimise.md). The optimisation logic is
// the sweeper's (sweeper/optimise/optimisation.hpp); the store only keeps rows.
#include <cstdint>
#include <optional>
#include <string>

#include "results/status.hpp"

namespace granudamp::results {

struct OptimisationRecord {
  std::int64_t optimisation_id = 0;
  std::string name, description_json;
  // A job's states (results/status.hpp): queued also when stopped and resumable, failed
  // also when no evaluation gave a feasible design.
  JobStatus status = JobStatus::queued;
  bool cancelled = false;
  std::string error;
  std::string base_json;  // the base scene's evaluation as JSON, "" before it ran
  std::optional<int> best_evaluation;
  double created_unix_s = 0, started_unix_s = 0, finished_unix_s = 0;  // 0: not yet
};

// One evaluated design point.
struct IterationRecord {
  std::int64_t optimisation_id = 0;
  int evaluation = 0;                        // 1, 2, ... in the order evaluated
  std::string design_json;                   // {"granules.mass_kg": 1.2, ...}
  std::optional<double> objective, scatter;  // nullopt: the evaluation failed
  std::string constraints_json = "{}";       // {"granule_mass_kg": 1.19, ...}
  bool feasible = false;
  std::optional<double> best_so_far;  // best feasible objective up to here
  bool new_best = false;              // this evaluation is that best (the first to reach it)
  std::int64_t sweep_id = 0;          // the sweep whose jobs evaluated it (0: none)
  std::string error;
  double created_unix_s = 0;
  // Version 12 (docs/optimise.md "Noise and fidelity"):
  std::optional<double> uncertainty;  // combined standard uncertainty of the objective (its unit)
  int fidelity = 0;                   // index into the description's fidelities (0 without any)
  int repeats = 1;                    // runs averaged (a confirmation has more than the others)
  std::string stage;                  // "grid", "promoted", "polish", "confirm"; "" before v12
  double planned_cpu_s = 0;           // the cost model's CPU time of the jobs it queued
};

}  // namespace granudamp::results
