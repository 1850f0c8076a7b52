#pragma once
// The results store: one SQLite file holding sweeps, their jobs, results and time series
// (docs/results.md). WAL mode, foreign keys on, busy_timeout set, schema versioned by
// PRAGMA user_version and migrated on open. Every method is one transaction: a process
// killed at any instant (kill -9) leaves either the state before or after the call.
//
// Safe to use from several threads and processes at once, one Store object per thread
// (a Store shared by threads is safe too, its calls taking turns). Every failure is a
// StoreError naming the file.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "results/error.hpp"
#include "results/optimisation_records.hpp"
#include "results/status.hpp"

namespace granudamp::results {

// One job of a sweep as the sweeper hands it over: a complete scene, its identity.
struct NewJob {
  std::string identity;    // hex hash of canonical scene JSON + engine model version
  std::string scene_json;  // canonical scene JSON
  std::string settle_key;  // hex hash of the scene's settle inputs ("" if none)
  // Swept parameters of this job, path -> value, for the results view's columns.
  std::vector<std::pair<std::string, double>> parameters;
  int repeat = 0;  // 0 .. repeats-1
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

// A job's Slurm task as the store owner submitted it (sweeper/slurm_scheduler.hpp).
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
};

// Which jobs a listing returns (Store::jobs_after).
struct JobFilter {
  std::int64_t sweep_id = 0;  // 0: every sweep
  std::optional<JobStatus> status;
};

// The answer given to a POST that carried an Idempotency-Key.
struct StoredAnswer {
  std::string request_hash;  // of the request it answered
  int status = 0;
  std::string body;
  std::string location;  // "" if none
};

// A sweep's jobs column by column (Store::sweep_columns): element i of every column is
// the sweep's i-th job in expansion order. A reused job shows its source's wall time and
// scalars; a job without a result has nullopt there.
struct SweepColumns {
  std::vector<std::int64_t> job_id, job_index, repeat, attempts;
  std::vector<std::string> status;
  std::vector<std::optional<std::int64_t>> reused_from;
  std::vector<std::optional<std::string>> error;
  std::vector<std::optional<double>> wall_time_s;
  // The swept parameters by dotted path (granules.mass_kg), in the order of the axes.
  std::vector<std::pair<std::string, std::vector<std::optional<double>>>> parameters;
  // The result scalars asked for, by dotted name, in the order asked.
  std::vector<std::pair<std::string, std::vector<std::optional<double>>>> scalars;
  // The scalar names of the sweep's first result, sorted (one engine version writes the
  // same names for every job); empty while it has none.
  std::vector<std::string> scalar_names;
};

class Store {
 public:
  enum class Access {
    read_write,  // create if needed, migrate, write
    // Reads only: nothing in the file or its directory is written (a store on a read-only
    // disk or in a directory this user cannot write); a store that needs migrating is
    // refused. Writing methods fail with StoreError.
    read_only,
  };
  // Opens (creating if needed) and migrates to the current schema version.
  explicit Store(const std::string& path, Access access = Access::read_write);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  static int schema_version();

  // Creates a sweep and queues its jobs in one transaction; a job whose identity already
  // has a succeeded result (in any sweep) is stored as succeeded, reused, pointing at it.
  // If a sweep with the same name and description hash (sha256_hex of description_json,
  // compared byte for byte: pass it canonical) exists, returns it unchanged (resume): no
  // job is added twice. description_json and every scene_json must be valid JSON.
  std::int64_t create_sweep(const std::string& name, const std::string& description_json,
                            const std::vector<NewJob>& jobs);

  // Atomically hands the oldest queued job of `sweep_id` (any sweep if 0; lowest index,
  // earlier sweeps first) to `worker` with a lease of `lease_s` seconds: running, attempts
  // + 1, started now. First requeues every running job whose lease has expired (attempts
  // kept, worker cleared). Two callers never get the same job.
  std::optional<JobRecord> claim_job(const std::string& worker, double lease_s,
                                     std::int64_t sweep_id = 0);
  // renew_lease, finish_job, fail_job and release_job act only while the job is running
  // under `worker`, and return whether they did: false means the lease is no longer this
  // worker's (it expired and another worker claimed the job, or the sweep was cancelled),
  // and nothing was written. A lease that expired but was not yet reclaimed still counts.
  //
  // renew_lease: the lease to now + lease_s, and progress (0-1; NaN leaves it as it was).
  bool renew_lease(std::int64_t job_id, const std::string& worker, double lease_s, double progress);
  // Status succeeded with result, scalars and series, in one transaction; queued jobs with
  // the same identity become reused from this one.
  bool finish_job(std::int64_t job_id, const std::string& worker, const JobOutput& output);
  bool fail_job(std::int64_t job_id, const std::string& worker, const std::string& error);
  // Running and queued jobs of the sweep become cancelled.
  void cancel_sweep(std::int64_t sweep_id);
  bool sweep_cancelled(std::int64_t sweep_id);
  // A running job back to queued (e.g. on shutdown), keeping its attempts.
  bool release_job(std::int64_t job_id, const std::string& worker);

  SweepCounts counts(std::int64_t sweep_id);
  std::optional<JobRecord> job(std::int64_t job_id);
  std::vector<JobRecord> jobs(std::int64_t sweep_id);
  // A reused job answers with its source's result and series; no result: nullopt / {}.
  std::optional<std::string> result_json(std::int64_t job_id);
  std::vector<double> series(std::int64_t job_id);

  // The flat results table (the SQL view `results_view`): one row per job, the swept
  // parameters as columns named by path with '.' -> '_', beside job_id, sweep_id, status,
  // reused, transmissibility_dB, bare_transmissibility_dB, damping_effect_dB, steps,
  // wall_time_s; after the view's columns, one per swept path the view lacks (from the
  // job's parameters); last, where a job of the table failed, `error`: the failed job's
  // stored error (NULL for the others). Rows in expansion order. Numbers are their shortest
  // round-trip text. sweep_id 0: all sweeps.
  struct Table {
    std::vector<std::string> columns;
    std::vector<std::vector<std::optional<std::string>>> rows;  // text form; null = NULL
  };
  Table results_table(std::int64_t sweep_id = 0);

  // The jobs of `sweep_id` with their swept parameters and the result scalars named in
  // `scalars`, column by column (store_sweep_columns.cpp): what a page that lists and
  // plots a whole sweep needs, read from the tables by their keys in one snapshot, not
  // through results_view (which parses every job's scene).
  SweepColumns sweep_columns(std::int64_t sweep_id, const std::vector<std::string>& scalars);

  // Queries for listings and the HTTP API (store_queries.cpp).
  std::optional<SweepRecord> sweep(std::int64_t sweep_id);
  // The sweep create_sweep would resume for this name and description, if there is one.
  std::optional<std::int64_t> find_sweep(const std::string& name,
                                         const std::string& description_json);
  // At most `limit` sweeps with ids above `after_id`, in id order: a page of a listing.
  std::vector<SweepRecord> sweeps_after(std::int64_t after_id, int limit);
  SweepState sweep_state(std::int64_t sweep_id);
  // At most `limit` jobs matching `filter` with ids above `after_job_id`, in id order.
  std::vector<JobRecord> jobs_after(const JobFilter& filter, std::int64_t after_job_id, int limit);
  // The answer stored under (scope, key), if any.
  std::optional<StoredAnswer> stored_answer(const std::string& scope, const std::string& key);
  // Stores `answer` under (scope, key) unless an answer is there already; returns the one
  // that is stored afterwards (the first, if two requests raced).
  StoredAnswer store_answer(const std::string& scope, const std::string& key,
                            const StoredAnswer& answer);

  // Settled beds shared between jobs (opaque blobs keyed by settle_key). The first bed
  // put under a key is kept: beds with the same key are the same by construction.
  void put_settled_bed(const std::string& settle_key, const std::string& blob);
  std::optional<std::string> settled_bed(const std::string& settle_key);

  // ---- Slurm tasks (store_slurm.cpp; docs/cluster.md) -----------------------------------
  // Records the tasks (replacing a job's earlier row), in one transaction.
  void put_slurm_tasks(const std::vector<SlurmTask>& tasks);
  // The rows of the jobs of `sweep_id` (0: every sweep) that are running under `worker`
  // and whose row is of their current attempt, in job order.
  std::vector<SlurmTask> slurm_tasks(std::int64_t sweep_id, const std::string& worker);

  // ---- Design optimisations (store_optimisations.cpp; docs/optimise.md) ----------------
  // Creates an optimisation (status queued), or returns the one with the same name and
  // description hash (sha256_hex of description_json, byte for byte): resume.
  std::int64_t create_optimisation(const std::string& name, const std::string& description_json);
  std::optional<OptimisationRecord> optimisation(std::int64_t optimisation_id);
  // At most `limit` optimisations with ids above `after_id`, in id order: a page of a listing.
  std::vector<OptimisationRecord> optimisations_after(std::int64_t after_id, int limit);
  // Raises the cancel flag that a running optimisation watches (it stops within a second
  // and ends cancelled); a queued one becomes cancelled at once. False if there is no such
  // optimisation or it has already ended (succeeded, failed).
  bool cancel_optimisation(std::int64_t optimisation_id);
  bool optimisation_cancelled(std::int64_t optimisation_id);
  // The status and, for an end state, the error ("" for none) and the finish time; running
  // sets the start time. Does not overwrite a cancelled optimisation's status.
  void set_optimisation_status(std::int64_t optimisation_id, JobStatus status,
                               const std::string& error = "");
  void set_optimisation_base(std::int64_t optimisation_id, const std::string& base_json);
  // Stores one evaluation (replacing a row with the same number) and, if it is marked
  // new_best, makes it the optimisation's best.
  void put_iteration(const IterationRecord& iteration);
  // Forgets evaluations `from_evaluation` and later (a history that took another path).
  void delete_iterations_from(std::int64_t optimisation_id, int from_evaluation);
  std::vector<IterationRecord> iterations(std::int64_t optimisation_id);
  // A scalar of a job's result by dotted name (a reused job answers with its source's);
  // nullopt if the job has no result or the result no such scalar.
  std::optional<double> result_scalar(std::int64_t job_id, const std::string& name);
  // A cancelled sweep back in business: the flag cleared, its cancelled jobs queued again
  // (attempts kept). For an evaluation's sweep that an earlier cancel stopped.
  void reopen_sweep(std::int64_t sweep_id);

  // ---- Moving results between stores (store_transfer.cpp; docs/results.md) ------------
  // The swept parameters a job was queued with, in the order of the sweep's axes.
  std::vector<std::pair<std::string, double>> job_parameters(std::int64_t job_id);
  // A succeeded job's output (a reused job answers with its source's); nullopt if none.
  std::optional<JobOutput> job_output(std::int64_t job_id);
  // A queued job becomes succeeded with `output`, computed elsewhere, exactly as
  // finish_job would leave it (queued jobs with its identity become reused from it).
  // False, and nothing written, if the job is not queued.
  bool import_result(std::int64_t job_id, const JobOutput& output);

 private:
  struct Impl;
  Impl* impl_;
};

}  // namespace granudamp::results
