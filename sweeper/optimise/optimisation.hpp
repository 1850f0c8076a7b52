#pragma once
// Design optimisation (schemas/optimisation.schema.json, docs/optimise.md): NLopt varies
// scene fields within bounds to minimise or maximise a result quantity. Each design point
// is evaluated by a sweep in the store (the base scene, `set`, the design values, the
// frequency band, the repeats), so every evaluation benefits from reuse by identity and a
// rerun replays from the store. NLopt and nlohmann/json stay out of this header (the HTTP
// server includes it).
//
// Everything wrong with a description is found by load_optimisation /
// parse_optimisation before anything is queued: InvalidDescription for malformed JSON or
// a schema violation, another granudamp::Error for a well-formed description that cannot
// run (an unknown path, empty bounds, an unknown algorithm), each with the JSON pointer
// into the description and what would be accepted.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/error.hpp"
#include "engine/io/scene_json.hpp"
#include "results/store.hpp"
#include "sweeper/optimise/rung_plan.hpp"
#include "sweeper/scheduling/scheduler.hpp"
#include "sweeper/sweeps/sweep.hpp"

namespace granudamp::sweeper {

enum class Scale { linear, log };
enum class Goal { minimise, maximise };
enum class Reduce { min, max, mean };

struct DesignVariable {
  std::string path;             // as written: "granules.mass_kg"
  std::string pointer;          // "/granules/mass_kg"
  double lower = 0, upper = 0;  // after tightening by scene-value constraints
  std::optional<double> start;
  Scale scale = Scale::linear;
};

struct Band {
  double start_Hz = 0, stop_Hz = 0;
  int num = 1;
};

struct Objective {
  std::string quantity;  // a result scalar by dotted name: "damping_effect_dB"
  Goal goal = Goal::maximise;
  std::optional<Band> band;  // none: the scene's frequency
  Reduce reduce = Reduce::mean;
};

// A bound on a result quantity: an inequality constraint. (Bounds on a design variable's
// scene field tighten its bounds instead and do not appear here.)
struct ResultConstraint {
  std::string quantity;
  std::optional<double> min, max;
};

// One rung of a multi-fidelity optimisation (docs/optimise.md "Noise and fidelity"): the
// overrides that make a job of this fidelity (applied after the description's `set`,
// before the design values), and the share of its designs promoted to the next rung.
struct Fidelity {
  std::string name;               // as written, or "fidelity N"
  std::vector<io::Override> set;  // e.g. numerics.duration_s = 0.1
  double keep = 1.0 / 3;          // successive halving's 1/eta
};

struct Optimisation {
  std::string name;
  // The base scene after `set`, as canonical scene JSON (design values are applied to it),
  // and the same parsed once, for loading each design from.
  std::string base_scene_json;
  io::SceneDocument base_scene;
  std::vector<DesignVariable> variables;
  Objective objective;
  std::vector<ResultConstraint> constraints;
  std::string algorithm = "default";  // an NLopt name ("LN_SBPLX") or "default"
  int max_evaluations = 0;
  int repeats = 1;
  unsigned long seed = 1;  // of NLopt's random numbers
  double xtol_rel = 1e-3, ftol_abs = 0, ftol_rel = 0, max_wall_time_s = 0;
  // Cheapest first; the last is the top fidelity, where the polish and the confirmation
  // run. Empty: one fidelity, the base scene as it is.
  std::vector<Fidelity> fidelities;
  // The best `confirm_designs` designs of the top fidelity evaluated again with
  // `confirm_repeats` runs each (0: no confirmation).
  int confirm_designs = 0, confirm_repeats = 1;
  double max_cpu_hours = 0;  // the cost model's CPU time budget; 0: none
  // The stored design map every evaluation is answered from by closed form (0: none;
  // docs/design-curves.md "The fast path"): variables of the link and the excitation only,
  // one fidelity, one repeat, no confirmation.
  std::int64_t design_map = 0;
  // "design_map": "auto": a stored map of the bed that answers the whole design space with a
  // measured error within numerics.accuracy_dB, where there is one (auto_design_map), else
  // DEM runs.
  bool design_map_auto = false;
  // The description in normal form: scene inline and after `set`, every default written.
  // What the store compares to resume, and what run_optimisation reads back (it is
  // itself a valid description).
  std::string description_json;
};

// Reads and checks an optimisation file; a relative "scene" path is relative to its
// directory.
Optimisation load_optimisation(const std::filesystem::path& file);
// The same from JSON text; a relative "scene" path is relative to `base_dir`; `origin`
// names the text in messages.
Optimisation parse_optimisation(std::string_view json_text, const std::filesystem::path& base_dir,
                                std::string_view origin = "optimisation");
// The same from a document parsed already (a request body the server read once).
Optimisation parse_optimisation(const DescriptionJson& parsed,
                                const std::filesystem::path& base_dir);

// What the run plans for each rung, before anything runs (`granudamp plan OPT.json`): the
// grid at the lowest fidelity, the designs promoted to each higher one (the planned share;
// designs within the noise of a rung's best are promoted too), the polish at the top and
// the confirmation. The same sizes the run uses.
std::vector<RungPlan> plan_rungs(const Optimisation& optimisation);

// The NLopt names a description accepts (besides "default"), in the order docs list them.
const std::vector<std::string>& accepted_algorithms();

// For "design_map": "auto": the stored map that answers every design of `optimisation`
// (each variable at its bounds, the band's frequencies) with a measured error within its
// base scene's numerics.accuracy_dB, 0 where none does, or where the optimisation is not
// one a map can answer (a variable of the bed, fidelities, repeats, a confirmation, an
// objective or a constraint no map answers).
std::int64_t auto_design_map(results::Store& store, const Optimisation& optimisation);

// Creates the stored optimisation (queued), or finds the one with the same name and
// description (resume). Returns its id.
std::int64_t queue_optimisation(results::Store& store, const Optimisation& optimisation);

// Runs one queued sweep (an evaluation's jobs) to its end and says how it ended. Returns
// RunEnd::stopped soon (within a second) once `stop` is raised, the sweep's unfinished
// jobs released to the queue or cancelled. The command line passes a runner that runs
// LocalScheduler on the sweep; a server one that waits while its own pool runs it.
using SweepRunner = std::function<RunEnd(std::int64_t sweep_id, const std::atomic<bool>& stop)>;

// The runner for a process whose worker pool already serves every sweep (a
// LocalScheduler with sweep_id 0 and RunSettings::wait_for_work, as `granudamp serve`
// runs): it only waits, looking at the sweep's counts every 0.1 s, until none of its jobs
// is queued or running (finished), the sweep is cancelled (cancelled) or `stop` rises
// (stopped; the pool keeps the jobs).
SweepRunner wait_for_pool(std::string db_path);

struct OptimisationProgress {
  int evaluations = 0;  // used of the budget, failed ones included
  int max_evaluations = 0;
  std::optional<double> best_objective;  // best feasible so far (the quantity's unit)
  int replayed = 0;                      // of `evaluations`, answered from the stored history
  double elapsed_s = 0;
  bool done = false;  // the last call, once the run ends (however it ends)
  // What the run is doing: "grid at 0.06 s", "promoted to 0.3 s", "polish at 0.3 s",
  // "confirm at 0.3 s" (each fidelity by its name; "the scene" without a ladder).
  std::string stage = {};
};
using OptimisationProgressCallback = std::function<void(const OptimisationProgress&)>;

enum class OptimisationEnd {
  succeeded,  // the budget or a stopping rule ended it with a feasible best design
  failed,     // no evaluation gave a feasible design (the error says why)
  cancelled,  // Store::cancel_optimisation; it stays cancelled
  stopped,    // `stop` was raised (e.g. SIGINT): status queued again, a rerun resumes
};

// Runs the stored optimisation: the base scene's evaluation, then the algorithm, each
// evaluation stored as it ends. An evaluation already in the stored history (same number,
// same design) is answered from it, so a stopped or killed optimisation run again replays
// the same deterministic path in seconds and continues. The cancel flag in the store and
// `stop` are watched every 0.25 s. An optimisation that already ended returns at once.
// Throws granudamp::Error for an unknown id and StoreError when the store fails.
OptimisationEnd run_optimisation(const std::string& db_path, std::int64_t optimisation_id,
                                 const SweepRunner& run_sweep, const std::atomic<bool>* stop,
                                 const OptimisationProgressCallback& progress = {});

// Runs the stored optimisations that are queued (or were running when a process died),
// one at a time and each at most once per call, their evaluations' sweeps run by the pool
// that takes the store's jobs (wait_for_pool), until `stop`. An optimisation that throws
// granudamp::Error is marked failed with its message, which `on_failure` is also given
// (a server logs it). StoreError is thrown on.
using OptimisationFailure =
    std::function<void(std::int64_t optimisation_id, const std::string& error)>;
void run_optimisation_queue(const std::string& db_path, const std::atomic<bool>& stop,
                            const OptimisationFailure& on_failure = {});

// The stored optimisation as one JSON document: {"id", "name", "status", "algorithm",
// "evaluations", "max_evaluations", "goal", "quantity", "variables": [{"path", "lower",
// "upper", "scale"}] (in the description's order), "best": {"design", "objective",
// "scatter", "evaluation", "sweep_id"} or null, "base": {"objective", "scatter",
// "constraints", "sweep_id", "error"?} or null, "history": [{"evaluation", "design",
// "objective", "scatter", "constraints", "feasible", "best_so_far", "sweep_id",
// "error"?, and since version 12 "uncertainty", "fidelity", "repeats", "stage",
// "planned_cpu_s"}], "optimum_set": [evaluation numbers] (the top fidelity's designs whose
// objective is within twice the combined uncertainty of the best's: those the data cannot
// tell from it), "rungs": [{"name", "fidelity", "evaluations", "planned_cpu_s"}] (what ran
// at each fidelity), "planned_cpu_s", "error"?, "created_unix_s", "started_unix_s",
// "finished_unix_s"}. Without
// the history (a listing's rows) "history" is left out; "evaluations" stays. Throws
// granudamp::Error for an unknown id.
std::string optimisation_json(results::Store& store, std::int64_t optimisation_id,
                              bool with_history = true);

}  // namespace granudamp::sweeper
