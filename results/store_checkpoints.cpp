// Checkpoints (results/checkpoints.hpp).
#include <string>

#include "results/store.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

bool Checkpoints::put(std::int64_t job_id, const std::string& worker,
                      const StoredCheckpoint& checkpoint) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  // The INSERT selects its row from the job only while the job is this worker's.
  Statement(impl_->db,
            "INSERT INTO checkpoints (job_id, worker, phase, step, blob, written_unix_s) "
            "SELECT id, ?2, ?3, ?4, ?5, ?6 FROM jobs "
            "WHERE id = ?1 AND status = 'running' AND worker = ?2 "
            "ON CONFLICT (job_id) DO UPDATE SET worker = excluded.worker, phase = excluded.phase, "
            "step = excluded.step, blob = excluded.blob, written_unix_s = excluded.written_unix_s",
            impl_->path)
      .bind(1, job_id)
      .bind(2, worker)
      .bind(3, checkpoint.phase)
      .bind(4, static_cast<std::int64_t>(checkpoint.step))
      .bind_blob(5, checkpoint.blob)
      .bind(6, now_unix_s())
      .run();
  const bool written = sqlite3_changes(impl_->db) == 1;
  transaction.commit();
  return written;
}

std::optional<StoredCheckpoint> Checkpoints::find(std::int64_t job_id) {
  std::lock_guard lock(impl_->mutex);
  Statement row(impl_->db,
                "SELECT blob, phase, step, worker, written_unix_s FROM checkpoints "
                "WHERE job_id = ?1",
                impl_->path);
  row.bind(1, job_id);
  if (!row.step()) return std::nullopt;
  return StoredCheckpoint{row.blob(0), row.text(1), static_cast<long>(row.integer(2)),
                          row.text(3), row.real(4)};
}

std::optional<StoredCheckpoint> Checkpoints::describe(std::int64_t job_id) {
  std::lock_guard lock(impl_->mutex);
  Statement row(impl_->db,
                "SELECT phase, step, worker, written_unix_s FROM checkpoints WHERE job_id = ?1",
                impl_->path);
  row.bind(1, job_id);
  if (!row.step()) return std::nullopt;
  return StoredCheckpoint{"", row.text(0), static_cast<long>(row.integer(1)), row.text(2),
                          row.real(3)};
}

}  // namespace granudamp::results
