#pragma once
// The rows the store hands out and takes in: sweeps, jobs, their outputs (results/store.hpp
// for the store itself, and its parts: job_queue.hpp, job_results.hpp, optimisations.hpp,
// settled_beds.hpp).
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "results/status.hpp"

namespace granudamp::results {

// One value of a table as SQLite holds it: NULL, an INTEGER, a REAL or a TEXT. Tables keep
// it so from the store to the HTTP answer and the CSV: a number never goes through text
// and back on the way (sweeper/sweeps/result_tables.hpp writes each kind once, at the end).
using Cell = std::variant<std::monostate, std::int64_t, double, std::string>;

// A finished job's output. `scalars` are every scalar of the engine's result (dotted
// names, e.g. "transmissibility_dB", "energy.dissipated_normal_J"; booleans as 0/1).
// results_view reads transmissibility_dB, bare_transmissibility_dB, damping_effect_dB,
// steps, granule_mass_kg and granule_count among them.
struct JobOutput {
  std::string result_json;
  std::vector<std::pair<std::string, double>> scalars;
  std::vector<double> series;  // row-major t,z1,z2,floor,ceiling,wall (6 per sample)
  double wall_time_s = 0;
};

// One job of a sweep as the sweeper hands it over: a complete scene, its identity.
struct NewJob {
  std::string identity;    // hex hash of canonical scene JSON + engine model version
  std::string scene_json;  // canonical scene JSON
  std::string settle_key;  // hex hash of the scene's settle inputs ("" if none)
  // Swept parameters of this job, path -> value, for the results view's columns.
  std::vector<std::pair<std::string, double>> parameters;
  int repeat = 0;  // 0 .. repeats-1
  // The cost model's CPU time for the job (0: not predicted); weighs it in the time left.
  double predicted_cpu_s = 0;
  // The job's output where it was answered before it was queued (a sweep answered from a
  // design map, sweeper/design_curves/fast_path.hpp: a closed form, milliseconds): the job
  // is stored succeeded with it, in create_sweep's transaction, so no worker ever claims it.
  std::optional<JobOutput> answered;
};

struct JobRecord {
  std::int64_t job_id = 0;
  std::int64_t sweep_id = 0;
  int index = 0;  // position in the sweep's expansion order
  int repeat = 0;
  std::string identity, scene_json, settle_key;
  JobStatus status = JobStatus::queued;
  int attempts = 0;
  double progress = 0;           // 0-1
  bool reused = false;           // result taken from an earlier job with the same identity
  std::int64_t reused_from = 0;  // that job (0 if not reused)
  std::string error;
  std::string worker;  // who holds the lease
  double lease_expires_unix_s = 0;
  double queued_unix_s = 0, started_unix_s = 0, finished_unix_s = 0;
};

struct SweepCounts {
  int queued = 0, running = 0, succeeded = 0, failed = 0, cancelled = 0;
  int total() const { return queued + running + succeeded + failed + cancelled; }
};

// A job's Slurm task as the store owner submitted it (sweeper/scheduling/slurm_scheduler.hpp).
struct SlurmTask {
  std::int64_t job_id = 0;
  std::string task;         // "ARRAYID_INDEX", as squeue and scancel name it
  std::string settle_task;  // the settle task it waits for, "" if none
  int attempt = 0;          // the job's attempts when it was submitted
  double submitted_unix_s = 0;
};

struct SweepRecord {
  std::int64_t sweep_id = 0;
  std::string name, description_json;
  double created_unix_s = 0;
  bool cancelled = false;
};

// A sweep's state in one read: its counts, and what an estimate of the time left needs.
struct SweepState {
  SweepCounts counts;
  double running_progress = 0;      // sum of the running jobs' progress (0-1 each)
  double first_started_unix_s = 0;  // earliest start of a job that ran here (0: none yet)
  double last_finished_unix_s = 0;  // latest finish of such a job (0: none yet)
  int finished_by_running = 0;      // succeeded or failed jobs that ran (not reused)
  // The work in predicted CPU seconds (NewJob::predicted_cpu_s; a job without one counts
  // as the mean of the sweep's predicted jobs, or 1 s where none is predicted):
  double finished_cpu_s = 0;      // of the finished_by_running jobs
  double running_done_cpu_s = 0;  // of the running jobs, times their progress
  double left_cpu_s = 0;          // of the queued jobs, and the running ones' rest
  double done_cpu_s() const { return finished_cpu_s + running_done_cpu_s; }
};

// Which jobs a listing returns (JobQueue::jobs_after).
struct JobFilter {
  std::int64_t sweep_id = 0;  // 0: every sweep
  std::optional<JobStatus> status;
};

// A sweep's jobs column by column (JobResults::sweep_columns): element i of every column is
// the sweep's i-th job in expansion order. A reused job shows its source's wall time and
// scalars; a job without a result has nullopt there. The store's one reader of a sweep's
// jobs fills it (results/store_sweep_columns.cpp); the results table is made from it too.
struct SweepColumns {
  std::vector<std::int64_t> job_id, sweep_id, job_index, repeat, attempts;
  std::vector<std::string> status;
  std::vector<std::optional<std::int64_t>> reused_from;
  std::vector<std::optional<std::string>> error;
  std::vector<std::optional<double>> wall_time_s;
  // The result's warnings joined by "; " (empty: none, or no result yet).
  std::vector<std::optional<std::string>> warnings;
  // The swept parameters by dotted path (granules.mass_kg), in the order of the axes.
  std::vector<std::pair<std::string, std::vector<std::optional<double>>>> parameters;
  // The result scalars asked for, by dotted name, in the order asked.
  std::vector<std::pair<std::string, std::vector<std::optional<double>>>> scalars;
  // The scalar names of the sweep's first result, sorted (one engine version writes the
  // same names for every job); empty while it has none.
  std::vector<std::string> scalar_names;
};

}  // namespace granudamp::results
