// The store's rows for design optimisations (schema version 4, docs/optimise.md).
#include <string>
#include <vector>

#include "results/digest.hpp"
#include "results/store.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

namespace {

constexpr std::string_view kOptimisationColumns =
    "id, name, description_json, status, cancelled, error, base_json, best_evaluation, "
    "created_unix_s, started_unix_s, finished_unix_s";

OptimisationRecord optimisation_record(const Statement& row, const std::string& path) {
  OptimisationRecord o;
  o.optimisation_id = row.integer(0);
  o.name = row.text(1);
  o.description_json = row.text(2);
  o.status = status_from(row.text(3), path, "an optimisation");
  o.cancelled = row.integer(4) != 0;
  o.error = row.text(5);
  o.base_json = row.text(6);
  if (!row.null(7)) o.best_evaluation = static_cast<int>(row.integer(7));
  o.created_unix_s = row.real(8);
  o.started_unix_s = row.real(9);
  o.finished_unix_s = row.real(10);
  return o;
}

std::optional<double> optional_real(const Statement& row, int column) {
  if (row.null(column)) return std::nullopt;
  return row.real(column);
}

void bind_optional(Statement& statement, int at, const std::optional<double>& value) {
  if (value) {
    statement.bind(at, *value);
  } else {
    statement.bind_null(at);
  }
}

}  // namespace

std::int64_t Optimisations::create_optimisation(const std::string& name,
                                                const std::string& description_json) {
  std::lock_guard lock(impl_->mutex);
  const std::string hash = sha256_hex(description_json);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement existing(impl_->db,
                     "SELECT id FROM optimisations WHERE name = ?1 AND description_hash = ?2",
                     impl_->path);
  existing.bind(1, name).bind(2, hash);
  if (existing.step()) return existing.integer(0);  // resume; nothing to commit
  Statement(impl_->db,
            "INSERT INTO optimisations (name, description_json, description_hash, "
            "created_unix_s) VALUES (?1, ?2, ?3, ?4)",
            impl_->path)
      .bind(1, name)
      .bind(2, description_json)
      .bind(3, hash)
      .bind(4, now_unix_s())
      .run();
  const std::int64_t id = sqlite3_last_insert_rowid(impl_->db);
  transaction.commit();
  return id;
}

std::optional<OptimisationRecord> Optimisations::optimisation(std::int64_t optimisation_id) {
  std::lock_guard lock(impl_->mutex);
  Statement row(impl_->db,
                "SELECT " + std::string(kOptimisationColumns) + " FROM optimisations WHERE id = ?1",
                impl_->path);
  row.bind(1, optimisation_id);
  if (!row.step()) return std::nullopt;
  return optimisation_record(row, impl_->path);
}

std::vector<OptimisationRecord> Optimisations::optimisations_after(std::int64_t after_id,
                                                                   int limit) {
  std::lock_guard lock(impl_->mutex);
  Statement row(impl_->db,
                "SELECT " + std::string(kOptimisationColumns) +
                    " FROM optimisations WHERE id > ?1 ORDER BY id LIMIT ?2",
                impl_->path);
  row.bind(1, after_id).bind(2, limit);
  std::vector<OptimisationRecord> list;
  while (row.step()) list.push_back(optimisation_record(row, impl_->path));
  return list;
}

bool Optimisations::cancel_optimisation(std::int64_t optimisation_id) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement status(impl_->db, "SELECT status FROM optimisations WHERE id = ?1", impl_->path);
  status.bind(1, optimisation_id);
  if (!status.step()) return false;
  const std::string now_status = status.text(0);
  if (now_status == "succeeded" || now_status == "failed") return false;
  // A queued optimisation has no run to notice the flag: it ends here.
  Statement(impl_->db,
            "UPDATE optimisations SET cancelled = 1, "
            "status = CASE WHEN status = 'queued' THEN 'cancelled' ELSE status END, "
            "finished_unix_s = CASE WHEN status = 'queued' THEN ?2 ELSE finished_unix_s END "
            "WHERE id = ?1",
            impl_->path)
      .bind(1, optimisation_id)
      .bind(2, now_unix_s())
      .run();
  transaction.commit();
  return true;
}

bool Optimisations::optimisation_cancelled(std::int64_t optimisation_id) {
  std::lock_guard lock(impl_->mutex);
  Statement row(impl_->db, "SELECT cancelled FROM optimisations WHERE id = ?1", impl_->path);
  row.bind(1, optimisation_id);
  return row.step() && row.integer(0) != 0;
}

void Optimisations::set_optimisation_status(std::int64_t optimisation_id, JobStatus status,
                                            const std::string& error) {
  std::lock_guard lock(impl_->mutex);
  const double now = now_unix_s();
  Statement update(impl_->db,
                   "UPDATE optimisations SET status = ?2, error = ?3, "
                   "started_unix_s = CASE WHEN ?2 = 'running' THEN ?4 ELSE started_unix_s END, "
                   "finished_unix_s = CASE WHEN ?5 THEN ?4 ELSE NULL END "
                   "WHERE id = ?1 AND status <> 'cancelled'",
                   impl_->path);
  update.bind(1, optimisation_id)
      .bind(2, to_string(status))
      .bind_text_or_null(3, error)
      .bind(4, now)
      .bind(5, is_end_state(status) ? 1 : 0)
      .run();
}

void Optimisations::set_optimisation_base(std::int64_t optimisation_id,
                                          const std::string& base_json) {
  std::lock_guard lock(impl_->mutex);
  Statement(impl_->db, "UPDATE optimisations SET base_json = ?2 WHERE id = ?1", impl_->path)
      .bind(1, optimisation_id)
      .bind(2, base_json)
      .run();
}

void Optimisations::put_iteration(const IterationRecord& it) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement insert(impl_->db,
                   "INSERT OR REPLACE INTO optimisation_iterations (optimisation_id, evaluation, "
                   "design_json, objective, scatter, constraints_json, feasible, best_so_far, "
                   "sweep_id, error, created_unix_s, uncertainty, fidelity, repeats, stage, "
                   "planned_cpu_s) "
                   "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16)",
                   impl_->path);
  insert.bind(1, it.optimisation_id)
      .bind(2, it.evaluation)
      .bind(3, it.design_json)
      .bind(6, it.constraints_json)
      .bind(7, it.feasible ? 1 : 0)
      .bind_text_or_null(10, it.error)
      .bind(11, it.created_unix_s > 0 ? it.created_unix_s : now_unix_s())
      .bind(13, it.fidelity)
      .bind(14, it.repeats)
      .bind(15, it.stage)
      .bind(16, it.planned_cpu_s);
  bind_optional(insert, 12, it.uncertainty);
  bind_optional(insert, 4, it.objective);
  bind_optional(insert, 5, it.scatter);
  bind_optional(insert, 8, it.best_so_far);
  if (it.sweep_id > 0) {
    insert.bind(9, it.sweep_id);
  } else {
    insert.bind_null(9);
  }
  insert.run();
  if (it.new_best) {
    Statement(impl_->db, "UPDATE optimisations SET best_evaluation = ?2 WHERE id = ?1", impl_->path)
        .bind(1, it.optimisation_id)
        .bind(2, it.evaluation)
        .run();
  }
  transaction.commit();
}

void Optimisations::delete_iterations_from(std::int64_t optimisation_id, int from_evaluation) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement(impl_->db,
            "DELETE FROM optimisation_iterations WHERE optimisation_id = ?1 AND evaluation >= ?2",
            impl_->path)
      .bind(1, optimisation_id)
      .bind(2, from_evaluation)
      .run();
  Statement(impl_->db,
            "UPDATE optimisations SET best_evaluation = NULL "
            "WHERE id = ?1 AND best_evaluation >= ?2",
            impl_->path)
      .bind(1, optimisation_id)
      .bind(2, from_evaluation)
      .run();
  transaction.commit();
}

std::vector<IterationRecord> Optimisations::iterations(std::int64_t optimisation_id) {
  std::lock_guard lock(impl_->mutex);
  Statement row(impl_->db,
                "SELECT optimisation_id, evaluation, design_json, objective, scatter, "
                "constraints_json, feasible, best_so_far, sweep_id, error, created_unix_s, "
                "uncertainty, fidelity, repeats, stage, planned_cpu_s "
                "FROM optimisation_iterations WHERE optimisation_id = ?1 ORDER BY evaluation",
                impl_->path);
  row.bind(1, optimisation_id);
  std::vector<IterationRecord> list;
  while (row.step()) {
    IterationRecord it;
    it.optimisation_id = row.integer(0);
    it.evaluation = static_cast<int>(row.integer(1));
    it.design_json = row.text(2);
    it.objective = optional_real(row, 3);
    it.scatter = optional_real(row, 4);
    it.constraints_json = row.text(5);
    it.feasible = row.integer(6) != 0;
    it.best_so_far = optional_real(row, 7);
    it.sweep_id = row.integer(8);
    it.error = row.text(9);
    it.created_unix_s = row.real(10);
    it.uncertainty = optional_real(row, 11);
    it.fidelity = static_cast<int>(row.integer(12));
    it.repeats = static_cast<int>(row.integer(13));
    it.stage = row.text(14);
    it.planned_cpu_s = row.real(15);
    list.push_back(std::move(it));
  }
  return list;
}

}  // namespace granudamp::results
