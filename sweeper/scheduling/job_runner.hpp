#pragma once
// One job from its stored record to the output the store keeps: the piece every
// scheduler shares (the local worker pool now, a cluster backend later), so that a job
// gives the same output wherever it runs.
#include <atomic>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "results/store.hpp"
#include "sweeper/sweeps/settled_beds.hpp"

namespace granudamp::sweeper {

// For tests (docs/cluster.md "The single-node test cluster", docs/reliability.md): with
// GRANUDAMP_WORKER_PAUSE_FILE=FILE in the environment, the first job of any process to write
// a checkpoint past step 0 (in the phase GRANUDAMP_WORKER_PAUSE_PHASE names, "settle" or
// "excite", if set) creates FILE, writes its process id and the checkpoint's step and phase
// into it, and stops its whole process (SIGSTOP) until it is continued (SIGCONT; Slurm sends
// one with any signal): a test can then signal it at a step it has reached, whatever the
// machine's load. A job that finds FILE there goes on. Without the variable: nothing.
// Called after each checkpoint a `granudamp worker` task or a local pool's job stores.
std::function<void(const CheckpointInfo&)> pause_after_checkpoint();

// Every number and boolean of a result, by dotted name ("energy.dissipated_normal_J"),
// booleans as 0/1; strings, nulls and arrays (warnings, branches) are not scalars: what the
// store keeps as a job's scalars.
std::vector<std::pair<std::string, double>> result_scalars(const nlohmann::json& result);

struct JobSettings {
  int threads = 1;                 // engine threads for this job (RunOptions::threads)
  bool share_settled_beds = true;  // false: every job settles its own bed
  const std::atomic<bool>* cancel = nullptr;
  std::function<void(double fraction)> on_progress;  // 0-1, about once a second

  // Checkpoints of damper jobs (engine/checkpoint.hpp), written when save_checkpoint is
  // set: one every checkpoint_interval_s of wall time (0: at every chance, 256 steps) and
  // one as the job stops while `stopping` says it stops to run again later (a worker told
  // to stop, SIGTERM), not for good.
  double checkpoint_interval_s = 300;
  std::function<bool()> stopping;
  std::function<void(const std::string& blob, const CheckpointInfo& info)> save_checkpoint;
  // The job's latest checkpoint ("": none). One that fails its checks is dropped, said
  // through `log`, and the job runs from its start.
  std::string resume_checkpoint;
  std::function<void(const std::string& line)> log;  // what a worker tells its operator
};

// Runs the job's scene (its canonical JSON as stored). Damper scenes with a settle key
// take their bed from `beds` (settling it if no job has yet) and excite from it. Throws
// granudamp::Error when the run fails and Cancelled when `cancel` was raised.
//
// The output: result_json is io::result_to_json; scalars every number and boolean of it
// by dotted name; series the damper's samples; wall_time_s the wall-clock time this job
// took here (a bed another job settled costs it nothing). A shared bed's steps are
// counted in "steps", as a run of its own would count them.
results::JobOutput run_job(const results::JobRecord& job, results::Store& store,
                           SettledBedCache& beds, const JobSettings& settings);

// Where a damper job with a settle key takes its bed from: the bed for `settle_key`,
// calling `settle` if there is none yet. The overload above uses the cache and the store;
// a Slurm task (granudamp worker) a bed file in the spool.
using BedSource = std::function<std::shared_ptr<const SettledBed>(
    const std::string& settle_key, const std::function<SettledBed()>& settle)>;
results::JobOutput run_job(const results::JobRecord& job, const BedSource& beds,
                           const JobSettings& settings);

// The options a job's engine runs with: its threads, cancel flag and progress.
RunOptions job_run_options(const JobSettings& settings);

// Settles the bed of a damper job (its scene with a settle key) as run_job does when it
// settles a shared bed itself, with the job's threads, cancel flag and checkpoints: what a
// Slurm settle task runs. Its checkpoints carry the job's identity; on_progress hears the
// fraction of settling done. The bed's resumed_at_step says where a resumed one began.
// Throws granudamp::Error when the scene is no damper scene or the run fails, and Cancelled.
SettledBed settle_job_bed(const results::JobRecord& job, const JobSettings& settings);

}  // namespace granudamp::sweeper
