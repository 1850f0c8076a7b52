#pragma once
// The store's job queue (Store::queue()): sweeps and their jobs, from queueing through the
// leases of the workers that run them to their end (succeeded, failed, cancelled), the
// listings of both, and the Slurm tasks a cluster run keeps per job (docs/results.md,
// docs/cluster.md). Every method is one transaction.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "results/records.hpp"
#include "results/store_part.hpp"

namespace granudamp::results {

class JobQueue : public internal::StorePart {
 public:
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
  // A cancelled sweep back in business: the flag cleared, its cancelled jobs queued again
  // (attempts kept). For an evaluation's sweep that an earlier cancel stopped.
  void reopen_sweep(std::int64_t sweep_id);
  // A queued job becomes succeeded with `output`, computed elsewhere, exactly as
  // finish_job would leave it (queued jobs with its identity become reused from it).
  // False, and nothing written, if the job is not queued.
  bool import_result(std::int64_t job_id, const JobOutput& output);
  SweepCounts counts(std::int64_t sweep_id);
  std::optional<JobRecord> job(std::int64_t job_id);
  std::vector<JobRecord> jobs(std::int64_t sweep_id);
  std::optional<SweepRecord> sweep(std::int64_t sweep_id);
  // The sweep create_sweep would resume for this name and description, if there is one.
  std::optional<std::int64_t> find_sweep(const std::string& name,
                                         const std::string& description_json);
  // At most `limit` sweeps with ids above `after_id`, in id order: a page of a listing.
  std::vector<SweepRecord> sweeps_after(std::int64_t after_id, int limit);
  SweepState sweep_state(std::int64_t sweep_id);
  // The weight of a job in sweep_state(sweep_id)'s figures of work: its predicted CPU
  // seconds, the mean of the predicted jobs where it has none, 1 s where none has one.
  double job_work_cpu_s(std::int64_t job_id, std::int64_t sweep_id);
  // At most `limit` jobs matching `filter` with ids above `after_job_id`, in id order.
  std::vector<JobRecord> jobs_after(const JobFilter& filter, std::int64_t after_job_id, int limit);
  // The swept parameters a job was queued with, in the order of the sweep's axes.
  std::vector<std::pair<std::string, double>> job_parameters(std::int64_t job_id);
  // Records the tasks (replacing a job's earlier row), in one transaction.
  void put_slurm_tasks(const std::vector<SlurmTask>& tasks);
  // The rows of the jobs of `sweep_id` (0: every sweep) that are running under `worker`
  // and whose row is of their current attempt, in job order.
  std::vector<SlurmTask> slurm_tasks(std::int64_t sweep_id, const std::string& worker);

 private:
  friend class Store;
  using StorePart::StorePart;
};

}  // namespace granudamp::results
