#pragma once
// Runs a queued sweep's jobs. The sweep logic (descriptions, expansion, identities) is
// not here: a scheduler only takes jobs from the store, runs each with run_job and hands
// the outcome back, so a cluster backend (Slurm) can replace the local pool by
// implementing the same interface.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>

#include "results/store.hpp"

namespace granudamp::sweeper {

struct RunSettings {
  int workers = 1;          // jobs at once
  int threads_per_job = 1;  // engine threads of each job
  bool share_settled_beds = true;
  double lease_s = 30;  // a job whose worker stops renewing is requeued after this
  double renew_every_s = 5;
  // Wall time between two checkpoints of a running damper job, kept in the store
  // (results/checkpoints.hpp; 0: every 256 steps). A job also writes one when `stop` is
  // raised, and a job claimed again resumes from its latest.
  double checkpoint_interval_s = 300;
  // Raised (e.g. by SIGINT): stop claiming, cancel the running engines, release their
  // jobs back to queued, return. Not the same as cancelling the sweep.
  const std::atomic<bool>* stop = nullptr;
  // A service's pool (granudamp serve): with sweep_id 0, the workers take the jobs of
  // every sweep and, when none is queued, wait for more until `stop` is raised.
  bool wait_for_work = false;
};

struct SweepProgress {
  results::SweepCounts counts;
  int finished_here = 0;  // jobs this run finished (succeeded or failed)
  double elapsed_s = 0;
  double eta_s = -1;  // < 0: not known yet
};

// The time a sweep has left at the rate its work went in `elapsed_s`, the work counted in
// predicted CPU seconds (results::SweepState), so that a job weighs by its size:
// elapsed_s * left / done. 0 when nothing is left; -1 (not known yet) while done is under
// 2 % of done + left.
double time_left_s(double elapsed_s, double done_cpu_s, double left_cpu_s);
using ProgressCallback = std::function<void(const SweepProgress&)>;
// How often a scheduler calls its ProgressCallback while jobs run (every backend alike).
inline constexpr std::chrono::milliseconds kProgressInterval{500};

enum class RunEnd {
  finished,   // no job of the sweep is queued or running
  cancelled,  // the sweep was cancelled (Store::cancel_sweep); its running jobs stopped
  stopped,    // RunSettings::stop was raised; unfinished jobs are queued again
};

class Scheduler {
 public:
  virtual ~Scheduler() = default;
  // Runs the queued jobs of `sweep_id` (0: of every sweep, oldest sweep first) in the store
  // at `db_path` until none is left (or, with settings.wait_for_work, until stopped), the
  // sweep is cancelled or settings.stop is raised; `progress` is called about twice a
  // second and once at the end. A job that fails is stored failed and the rest go on.
  // Throws only when the store itself fails.
  virtual RunEnd run(const std::string& db_path, std::int64_t sweep_id, const RunSettings& settings,
                     const ProgressCallback& progress) = 0;
};

// Worker threads in this process, each with its own Store connection and a heartbeat
// that renews its job's lease and watches for cancellation (every 0.25 s), so a
// cancelled job stops within a second. On start it requeues jobs left running by a
// worker of a process on this host that no longer exists (killed with kill -9), rather
// than waiting for their leases to expire.
class LocalScheduler final : public Scheduler {
 public:
  RunEnd run(const std::string& db_path, std::int64_t sweep_id, const RunSettings& settings,
             const ProgressCallback& progress) override;
};

}  // namespace granudamp::sweeper
