// The job queue (results/job_queue.hpp): queueing a sweep, the leases of its jobs, their
// ends, and their counts and records. Listings are in store_queries.cpp, Slurm tasks in
// store_slurm.cpp.
#include <sqlite3.h>

#include <cmath>
#include <string>
#include <vector>

#include "results/digest.hpp"
#include "results/series_codec.hpp"
#include "results/store.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

std::int64_t JobQueue::create_sweep(const std::string& name, const std::string& description_json,
                                    const std::vector<NewJob>& jobs) {
  // Everything that can be refused is checked before the transaction starts.
  std::vector<std::string> answered_series(jobs.size());
  for (std::size_t index = 0; index < jobs.size(); ++index) {
    if (!jobs[index].answered) continue;
    check_output(impl_->path, 0, *jobs[index].answered);
    answered_series[index] = encode_series(jobs[index].answered->series, kSeriesColumns);
  }
  std::lock_guard lock(impl_->mutex);
  const std::string hash = sha256_hex(description_json);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement existing(impl_->db, "SELECT id FROM sweeps WHERE name = ?1 AND description_hash = ?2",
                     impl_->path);
  existing.bind(1, name).bind(2, hash);
  if (existing.step()) return existing.integer(0);  // resume; nothing to commit

  const double now = now_unix_s();
  Statement sweep(impl_->db,
                  "INSERT INTO sweeps (name, description_json, description_hash, created_unix_s) "
                  "VALUES (?1, ?2, ?3, ?4)",
                  impl_->path);
  sweep.bind(1, name).bind(2, description_json).bind(3, hash).bind(4, now).run();
  const std::int64_t sweep_id = sqlite3_last_insert_rowid(impl_->db);

  Statement job(impl_->db,
                "INSERT INTO jobs (sweep_id, job_index, repeat, identity, scene_json, settle_key, "
                "status, progress, reused, reused_from, queued_unix_s, finished_unix_s, "
                "predicted_cpu_s) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)",
                impl_->path);
  Statement parameter(impl_->db,
                      "INSERT INTO job_parameters (job_id, path, position, value) "
                      "VALUES (?1, ?2, ?3, ?4)",
                      impl_->path);
  for (std::size_t index = 0; index < jobs.size(); ++index) {
    const NewJob& new_job = jobs[index];
    const std::int64_t source = impl_->reuse_source(new_job.identity);
    // Answered before it was queued (and not reused): succeeded with its own output.
    const bool answered = !source && new_job.answered.has_value();
    job.reset();
    job.bind(1, sweep_id)
        .bind(2, static_cast<std::int64_t>(index))
        .bind(3, new_job.repeat)
        .bind(4, new_job.identity)
        .bind(5, new_job.scene_json)
        .bind_text_or_null(6, new_job.settle_key)
        .bind(7, source || answered ? "succeeded" : "queued")
        .bind(8, source || answered ? 1.0 : 0.0)
        .bind(9, source ? 1 : 0)
        .bind(11, now);
    if (source) job.bind(10, source);
    if (source || answered) job.bind(12, now);
    if (new_job.predicted_cpu_s > 0) job.bind(13, new_job.predicted_cpu_s);
    job.run();
    const std::int64_t job_id = sqlite3_last_insert_rowid(impl_->db);
    if (answered) {
      insert_output(impl_->db, impl_->path, job_id, new_job.identity, *new_job.answered,
                    answered_series[index], now);
    }
    for (std::size_t position = 0; position < new_job.parameters.size(); ++position) {
      const auto& [path, value] = new_job.parameters[position];
      parameter.reset();
      parameter.bind(1, job_id)
          .bind(2, path)
          .bind(3, static_cast<std::int64_t>(position))
          .bind(4, value)
          .run();
    }
  }
  transaction.commit();
  return sweep_id;
}

std::optional<JobRecord> JobQueue::claim_job(const std::string& worker, double lease_s,
                                             std::int64_t sweep_id) {
  if (worker.empty() || !(lease_s > 0)) {
    throw StoreError(impl_->path + ": claim_job needs a worker name and a lease > 0 s (got \"" +
                     worker + "\", " + round_trip_text(lease_s) + " s)");
  }
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  const double now = now_unix_s();
  impl_->requeue_expired(now);
  Statement claim(impl_->db,
                  "UPDATE jobs SET status = 'running', worker = ?1, lease_expires_unix_s = ?2, "
                  "attempts = attempts + 1, progress = 0, error = NULL, started_unix_s = ?3, "
                  "finished_unix_s = NULL "
                  "WHERE id = (SELECT id FROM jobs WHERE status = 'queued' "
                  "AND (?4 = 0 OR sweep_id = ?4) ORDER BY sweep_id, job_index LIMIT 1) "
                  "RETURNING " +
                      std::string(kJobColumns),
                  impl_->path);
  claim.bind(1, worker).bind(2, now + lease_s).bind(3, now).bind(4, sweep_id);
  std::optional<JobRecord> job;
  if (claim.step()) job = job_record(claim, impl_->path);
  claim.run();
  transaction.commit();
  return job;
}

bool JobQueue::renew_lease(std::int64_t job_id, const std::string& worker, double lease_s,
                           double progress) {
  if (!(lease_s > 0)) {
    throw StoreError(impl_->path + ": renew_lease needs a lease > 0 s, not " +
                     round_trip_text(lease_s));
  }
  std::lock_guard lock(impl_->mutex);
  Statement renew(impl_->db,
                  "UPDATE jobs SET lease_expires_unix_s = ?1, progress = COALESCE(?2, progress) "
                  "WHERE id = ?3 AND status = 'running' AND worker = ?4",
                  impl_->path);
  renew.bind(1, now_unix_s() + lease_s).bind(3, job_id).bind(4, worker);
  if (!std::isnan(progress)) renew.bind(2, std::clamp(progress, 0.0, 1.0));
  renew.run();
  return sqlite3_changes(impl_->db) == 1;
}

namespace internal {

void check_output(const std::string& path, std::int64_t job_id, const JobOutput& output) {
  for (const auto& [name, value] : output.scalars) {
    if (std::isnan(value)) {
      throw StoreError(path + ": job " + std::to_string(job_id) + "'s result scalar " + name +
                       " is NaN; a result holds numbers only");
    }
  }
}

void insert_output(sqlite3* db, const std::string& path, std::int64_t job_id,
                   const std::string& identity, const JobOutput& output,
                   const std::string& series_blob, double now) {
  Statement(db,
            "INSERT INTO results (job_id, result_json, wall_time_s, result_sha256, warnings) "
            "VALUES (?1, ?2, ?3, granudamp_sha256(?2), "
            "COALESCE(json_extract(?2, '$.warnings'), '[]'))",
            path)
      .bind(1, job_id)
      .bind(2, output.result_json)
      .bind(3, output.wall_time_s)
      .run();
  Statement scalar(db, "INSERT INTO result_scalars (job_id, name, value) VALUES (?1, ?2, ?3)",
                   path);
  for (const auto& [name, value] : output.scalars) {
    scalar.reset();
    scalar.bind(1, job_id).bind(2, name).bind(3, value).run();
  }
  Statement(db,
            "INSERT INTO series (job_id, blob, blob_sha256) VALUES (?1, ?2, granudamp_sha256(?2))",
            path)
      .bind(1, job_id)
      .bind_blob(2, series_blob)
      .run();
  // Its checkpoint, and those of the queued jobs with its identity, are of no more use.
  Statement(db,
            "DELETE FROM checkpoints WHERE job_id IN "
            "(SELECT id FROM jobs WHERE identity = ?1 AND status IN ('queued', 'succeeded'))",
            path)
      .bind(1, identity)
      .run();
  // Jobs queued with this identity (in this sweep or another) need not run any more.
  Statement(db,
            "UPDATE jobs SET status = 'succeeded', reused = 1, reused_from = ?1, progress = 1, "
            "finished_unix_s = ?2 WHERE identity = ?3 AND status = 'queued'",
            path)
      .bind(1, job_id)
      .bind(2, now)
      .bind(3, identity)
      .run();
}

}  // namespace internal

bool JobQueue::finish_job(std::int64_t job_id, const std::string& worker, const JobOutput& output) {
  // Everything that can be refused is checked before the transaction starts.
  check_output(impl_->path, job_id, output);
  const std::string series_blob = encode_series(output.series, kSeriesColumns);

  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  const double now = now_unix_s();
  Statement finish(
      impl_->db,
      "UPDATE jobs SET status = 'succeeded', progress = 1, lease_expires_unix_s = NULL, "
      "finished_unix_s = ?1 WHERE id = ?2 AND status = 'running' AND worker = ?3 "
      "RETURNING identity",
      impl_->path);
  finish.bind(1, now).bind(2, job_id).bind(3, worker);
  if (!finish.step()) return false;  // rolled back: not this worker's any more
  const std::string identity = finish.text(0);
  finish.run();
  insert_output(impl_->db, impl_->path, job_id, identity, output, series_blob, now);
  transaction.commit();
  return true;
}

bool JobQueue::fail_job(std::int64_t job_id, const std::string& worker, const std::string& error) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement fail(impl_->db,
                 "UPDATE jobs SET status = 'failed', error = ?1, lease_expires_unix_s = NULL, "
                 "finished_unix_s = ?2 WHERE id = ?3 AND status = 'running' AND worker = ?4",
                 impl_->path);
  fail.bind(1, error).bind(2, now_unix_s()).bind(3, job_id).bind(4, worker).run();
  if (sqlite3_changes(impl_->db) != 1) return false;
  // A failed job runs again only by a new sweep's job, which has no use for its state.
  Statement(impl_->db, "DELETE FROM checkpoints WHERE job_id = ?1", impl_->path)
      .bind(1, job_id)
      .run();
  transaction.commit();
  return true;
}

void JobQueue::cancel_sweep(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement(impl_->db, "UPDATE sweeps SET cancelled = 1 WHERE id = ?1", impl_->path)
      .bind(1, sweep_id)
      .run();
  if (sqlite3_changes(impl_->db) != 1) {
    throw StoreError(impl_->path + ": there is no sweep " + std::to_string(sweep_id) +
                     " to cancel");
  }
  Statement(impl_->db,
            "UPDATE jobs SET status = 'cancelled', lease_expires_unix_s = NULL, "
            "finished_unix_s = ?1 WHERE sweep_id = ?2 AND status IN ('queued', 'running')",
            impl_->path)
      .bind(1, now_unix_s())
      .bind(2, sweep_id)
      .run();
  transaction.commit();
}

bool JobQueue::sweep_cancelled(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Statement sweep(impl_->db, "SELECT cancelled FROM sweeps WHERE id = ?1", impl_->path);
  sweep.bind(1, sweep_id);
  if (!sweep.step()) {
    throw StoreError(impl_->path + ": there is no sweep " + std::to_string(sweep_id));
  }
  return sweep.integer(0) != 0;
}

bool JobQueue::release_job(std::int64_t job_id, const std::string& worker) {
  std::lock_guard lock(impl_->mutex);
  Statement release(
      impl_->db,
      "UPDATE jobs SET status = 'queued', worker = NULL, lease_expires_unix_s = NULL, "
      "progress = 0 WHERE id = ?1 AND status = 'running' AND worker = ?2",
      impl_->path);
  release.bind(1, job_id).bind(2, worker).run();
  return sqlite3_changes(impl_->db) == 1;
}

SweepCounts JobQueue::counts(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Statement count(impl_->db,
                  "SELECT status, count(*) FROM jobs WHERE ?1 = 0 OR sweep_id = ?1 GROUP BY status",
                  impl_->path);
  count.bind(1, sweep_id);
  SweepCounts counts;
  while (count.step()) {
    const int n = static_cast<int>(count.integer(1));
    switch (status_from(count.text(0), impl_->path)) {
      case JobStatus::queued:
        counts.queued = n;
        break;
      case JobStatus::running:
        counts.running = n;
        break;
      case JobStatus::succeeded:
        counts.succeeded = n;
        break;
      case JobStatus::failed:
        counts.failed = n;
        break;
      case JobStatus::cancelled:
        counts.cancelled = n;
        break;
    }
  }
  return counts;
}

std::optional<JobRecord> JobQueue::job(std::int64_t job_id) {
  std::lock_guard lock(impl_->mutex);
  Statement job(impl_->db, "SELECT " + std::string(kJobColumns) + " FROM jobs WHERE id = ?1",
                impl_->path);
  job.bind(1, job_id);
  if (!job.step()) return std::nullopt;
  return job_record(job, impl_->path);
}

std::vector<JobRecord> JobQueue::jobs(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Statement job(impl_->db,
                "SELECT " + std::string(kJobColumns) +
                    " FROM jobs WHERE ?1 = 0 OR sweep_id = ?1 ORDER BY sweep_id, job_index",
                impl_->path);
  job.bind(1, sweep_id);
  std::vector<JobRecord> jobs;
  while (job.step()) jobs.push_back(job_record(job, impl_->path));
  return jobs;
}

void JobQueue::reopen_sweep(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement(impl_->db, "UPDATE sweeps SET cancelled = 0 WHERE id = ?1 AND cancelled = 1",
            impl_->path)
      .bind(1, sweep_id)
      .run();
  Statement(impl_->db,
            "UPDATE jobs SET status = 'queued', progress = 0, worker = NULL, "
            "lease_expires_unix_s = NULL, finished_unix_s = NULL "
            "WHERE sweep_id = ?1 AND status = 'cancelled'",
            impl_->path)
      .bind(1, sweep_id)
      .run();
  transaction.commit();
}

}  // namespace granudamp::results
