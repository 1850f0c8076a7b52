// The job queue's read queries for listings and the HTTP API.
#include <string>
#include <vector>

#include "results/digest.hpp"
#include "results/store.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

namespace {

SweepRecord sweep_record(const Statement& row) {
  SweepRecord sweep;
  sweep.sweep_id = row.integer(0);
  sweep.name = row.text(1);
  sweep.description_json = row.text(2);
  sweep.created_unix_s = row.real(3);
  sweep.cancelled = row.integer(4) != 0;
  return sweep;
}

constexpr std::string_view kSweepColumns = "id, name, description_json, created_unix_s, cancelled";

}  // namespace

std::optional<SweepRecord> JobQueue::sweep(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Statement sweep(impl_->db, "SELECT " + std::string(kSweepColumns) + " FROM sweeps WHERE id = ?1",
                  impl_->path);
  sweep.bind(1, sweep_id);
  if (!sweep.step()) return std::nullopt;
  return sweep_record(sweep);
}

std::optional<std::int64_t> JobQueue::find_sweep(const std::string& name,
                                                 const std::string& description_json) {
  std::lock_guard lock(impl_->mutex);
  Statement sweep(impl_->db, "SELECT id FROM sweeps WHERE name = ?1 AND description_hash = ?2",
                  impl_->path);
  sweep.bind(1, name).bind(2, sha256_hex(description_json));
  if (!sweep.step()) return std::nullopt;
  return sweep.integer(0);
}

std::vector<SweepRecord> JobQueue::sweeps_after(std::int64_t after_id, int limit) {
  std::lock_guard lock(impl_->mutex);
  Statement sweep(impl_->db,
                  "SELECT " + std::string(kSweepColumns) +
                      " FROM sweeps WHERE id > ?1 ORDER BY id LIMIT ?2",
                  impl_->path);
  sweep.bind(1, after_id).bind(2, limit);
  std::vector<SweepRecord> sweeps;
  while (sweep.step()) sweeps.push_back(sweep_record(sweep));
  return sweeps;
}

namespace {
// j: the jobs of sweep ?1 (0: every sweep), each with c, its weight in the figures of
// work: its predicted CPU time, the mean of the predicted jobs where it has none, 1 s
// where no job has one (then every job weighs the same).
constexpr std::string_view kJobWorkCte =
    "WITH mean AS (SELECT COALESCE(avg(predicted_cpu_s), 1.0) AS cpu_s FROM jobs "
    "WHERE ?1 = 0 OR sweep_id = ?1), "
    "j AS (SELECT jobs.*, COALESCE(jobs.predicted_cpu_s, mean.cpu_s) AS c FROM jobs, mean "
    "WHERE ?1 = 0 OR sweep_id = ?1) ";
}  // namespace

double JobQueue::job_work_cpu_s(std::int64_t job_id, std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Statement weight(impl_->db, std::string(kJobWorkCte) + "SELECT c FROM j WHERE id = ?2",
                   impl_->path);
  weight.bind(1, sweep_id).bind(2, job_id);
  return weight.step() ? weight.real(0) : 0;
}

SweepState JobQueue::sweep_state(std::int64_t sweep_id) {
  SweepState state;
  state.counts = counts(sweep_id);
  std::lock_guard lock(impl_->mutex);
  // c: a job's weight (kJobWorkCte).
  Statement figures(
      impl_->db,
      std::string(kJobWorkCte) +
          "SELECT COALESCE(sum(CASE WHEN status = 'running' THEN progress END), 0), "
          "COALESCE(min(CASE WHEN reused = 0 THEN started_unix_s END), 0), "
          "COALESCE(max(CASE WHEN reused = 0 AND status IN ('succeeded', 'failed') "
          "THEN finished_unix_s END), 0), "
          "count(CASE WHEN reused = 0 AND status IN ('succeeded', 'failed') THEN 1 END), "
          "COALESCE(sum(CASE WHEN reused = 0 AND status IN ('succeeded', 'failed') THEN c END), "
          "0), "
          "COALESCE(sum(CASE WHEN status = 'running' THEN c * progress END), 0), "
          "COALESCE(sum(CASE WHEN status = 'queued' THEN c "
          "WHEN status = 'running' THEN c * (1 - progress) END), 0) "
          "FROM j",
      impl_->path);
  figures.bind(1, sweep_id);
  if (figures.step()) {
    state.running_progress = figures.real(0);
    state.first_started_unix_s = figures.real(1);
    state.last_finished_unix_s = figures.real(2);
    state.finished_by_running = static_cast<int>(figures.integer(3));
    state.finished_cpu_s = figures.real(4);
    state.running_done_cpu_s = figures.real(5);
    state.left_cpu_s = figures.real(6);
  }
  return state;
}

std::vector<JobRecord> JobQueue::jobs_after(const JobFilter& filter, std::int64_t after_job_id,
                                            int limit) {
  std::lock_guard lock(impl_->mutex);
  Statement job(impl_->db,
                "SELECT " + std::string(kJobColumns) +
                    " FROM jobs WHERE id > ?1 AND (?2 = 0 OR sweep_id = ?2) "
                    "AND (?3 IS NULL OR status = ?3) ORDER BY id LIMIT ?4",
                impl_->path);
  job.bind(1, after_job_id).bind(2, filter.sweep_id);
  if (filter.status) {
    job.bind(3, to_string(*filter.status));
  } else {
    job.bind_null(3);
  }
  job.bind(4, limit);
  std::vector<JobRecord> jobs;
  while (job.step()) jobs.push_back(job_record(job, impl_->path));
  return jobs;
}

std::optional<JobStatus> parse_job_status(const std::string& text) {
  for (int i = 0; i < 5; ++i) {
    if (text == kStatusNames[i]) return static_cast<JobStatus>(i);
  }
  return std::nullopt;
}

}  // namespace granudamp::results
