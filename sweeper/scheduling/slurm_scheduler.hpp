#pragma once
// Runs a sweep's jobs as Slurm job arrays (docs/cluster.md). This process, the store's
// owner, stays its only writer: it writes each job's scene to a task file in the spool
// directory (on a file system the nodes share), submits the tasks with sbatch --array,
// follows them with squeue, reads back the result files the tasks write (granudamp
// worker) and stores them. Jobs that share a settle key wait (afterok) for one settle
// task that writes their bed to the spool.
//
// What survives: each job's task is recorded in the store (slurm_tasks) as it is
// submitted, so an owner killed at any instant and started again follows the same tasks
// and ingests what they wrote meanwhile; finish_job stores a result once. A task that
// ends without a result (scancel, timeout, preemption, node failure, a crash) is
// submitted again until the job has had max_attempts; after that the job fails with how
// its last task ended and where its log is. A task writes its checkpoints to the spool
// (every RunSettings::checkpoint_interval_s, and when told to stop: SIGTERM at its time
// limit or on preemption, SIGUSR1 ahead of the limit with warning_signal_s); this owner
// stores each in the store's checkpoints, and a task submitted again resumes from the
// latest (docs/reliability.md "Checkpoints"). A task whose job failed in the engine stores
// that error at once (running it again would fail the same way). Logs of failed tasks are
// kept in the spool.
//
// Stopping (RunSettings::stop) leaves the tasks running in Slurm and their jobs running
// in the store: the next run adopts them. Cancelling the sweep scancels its tasks.
#include <string>
#include <vector>

#include "sweeper/scheduling/scheduler.hpp"

namespace granudamp::sweeper {

struct SlurmSettings {
  std::string spool_dir = "granudamp-spool";  // shared by this process and the nodes
  std::string worker_command;  // the granudamp executable as the nodes find it (required)
  std::string partition;       // sbatch --partition; "" the cluster's default
  std::string account;         // sbatch --account; "" the user's default
  std::string time_limit;      // sbatch --time per task ("30", "2:00:00", "1-12"); "" default
  int cpus_per_task = 0;       // sbatch --cpus-per-task; 0: RunSettings::threads_per_job
  std::string memory;          // sbatch --mem per task ("2G", "500M"); "" the default
  std::vector<std::string> extra_sbatch_args;  // appended to every sbatch as given
  int max_running_tasks = 0;                   // an array's %N; 0: RunSettings::workers
  int max_attempts = 3;                        // tasks a job gets before it fails
  // sbatch --signal=B:USR1@S: Slurm warns each task S seconds before its time limit, and
  // the task checkpoints and stops to be submitted again. 0: no warning (a task still
  // checkpoints on the SIGTERM of its time limit, KillWait seconds before the SIGKILL).
  int warning_signal_s = 0;
  double poll_interval_s = 2;                  // squeue and the spool looked at this often
  // How long a task that has ended may take for its result file to be seen (a shared
  // file system may show it late) before the task counts as ended without one.
  double result_grace_s = 10;
};

// Throws Error (refused, no pointer) naming the setting (as its command-line option), with
// what it accepts as the field's accepted, when a setting is wrong.
void check_slurm_settings(const SlurmSettings& settings);

// What a run measured, for docs/cluster.md and the end-of-sweep line.
struct SlurmRunStats {
  int tasks_submitted = 0;  // run and settle tasks
  int arrays_submitted = 0;
  double submit_s = 0;  // writing task files and running sbatch
  int results_ingested = 0;
  double ingest_s = 0;  // reading result files and storing them
};

class SlurmScheduler final : public Scheduler {
 public:
  explicit SlurmScheduler(SlurmSettings settings);
  RunEnd run(const std::string& db_path, std::int64_t sweep_id, const RunSettings& settings,
             const ProgressCallback& progress) override;
  SlurmRunStats stats() const { return stats_; }

 private:
  SlurmSettings settings_;
  SlurmRunStats stats_;
};

// The worker name under which the owner holds its jobs' leases.
inline constexpr const char* kSlurmWorker = "slurm";

}  // namespace granudamp::sweeper
