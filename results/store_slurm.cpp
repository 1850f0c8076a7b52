// The store's rows for jobs run as Slurm tasks (schema version 5, docs/cluster.md).
#include <string>
#include <vector>

#include "results/store.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

void JobQueue::put_slurm_tasks(const std::vector<SlurmTask>& tasks) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement put(impl_->db,
                "INSERT OR REPLACE INTO slurm_tasks (job_id, task, settle_task, attempt, "
                "submitted_unix_s) VALUES (?1, ?2, ?3, ?4, ?5)",
                impl_->path);
  for (const SlurmTask& t : tasks) {
    put.bind(1, t.job_id)
        .bind(2, t.task)
        .bind_text_or_null(3, t.settle_task)
        .bind(4, t.attempt)
        .bind(5, t.submitted_unix_s)
        .run();
    put.reset();
  }
  transaction.commit();
}

std::vector<SlurmTask> JobQueue::slurm_tasks(std::int64_t sweep_id, const std::string& worker) {
  std::lock_guard lock(impl_->mutex);
  Statement rows(impl_->db,
                 "SELECT t.job_id, t.task, t.settle_task, t.attempt, t.submitted_unix_s "
                 "FROM slurm_tasks AS t JOIN jobs AS j ON j.id = t.job_id "
                 "WHERE j.status = 'running' AND j.worker = ?2 AND j.attempts = t.attempt "
                 "AND (?1 = 0 OR j.sweep_id = ?1) ORDER BY t.job_id",
                 impl_->path);
  rows.bind(1, sweep_id).bind(2, worker);
  std::vector<SlurmTask> tasks;
  while (rows.step()) {
    tasks.push_back({rows.integer(0), rows.text(1), rows.text(2), static_cast<int>(rows.integer(3)),
                     rows.real(4)});
  }
  return tasks;
}

}  // namespace granudamp::results
