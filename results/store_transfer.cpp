// Reading a job's whole record out of a store and writing one computed elsewhere into
// another: what `granudamp export` and `granudamp import` (sweeper/sweeps/transfer.hpp) use.
#include <string>
#include <utility>
#include <vector>

#include "results/series_codec.hpp"
#include "results/store.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

std::vector<std::pair<std::string, double>> JobQueue::job_parameters(std::int64_t job_id) {
  std::lock_guard lock(impl_->mutex);
  Statement rows(impl_->db,
                 "SELECT path, value FROM job_parameters WHERE job_id = ?1 ORDER BY position",
                 impl_->path);
  rows.bind(1, job_id);
  std::vector<std::pair<std::string, double>> parameters;
  while (rows.step()) parameters.emplace_back(rows.text(0), rows.real(1));
  return parameters;
}

std::optional<JobOutput> JobResults::job_output(std::int64_t job_id) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::read);  // one snapshot
  Statement result(impl_->db,
                   "SELECT r.job_id, r.result_json, r.wall_time_s, r.result_sha256 FROM jobs AS j "
                   "JOIN results AS r "
                   "ON r.job_id = COALESCE(j.reused_from, j.id) WHERE j.id = ?1",
                   impl_->path);
  result.bind(1, job_id);
  if (!result.step()) return std::nullopt;
  const std::int64_t source = result.integer(0);
  JobOutput output;
  output.result_json = result.text(1);
  internal::check_checksum(impl_->path, source, "result", output.result_json, result.text(3));
  output.wall_time_s = result.real(2);
  Statement scalars(impl_->db,
                    "SELECT name, value FROM result_scalars WHERE job_id = ?1 ORDER BY name",
                    impl_->path);
  scalars.bind(1, source);
  while (scalars.step()) output.scalars.emplace_back(scalars.text(0), scalars.real(1));
  Statement series(impl_->db, "SELECT blob, blob_sha256 FROM series WHERE job_id = ?1",
                   impl_->path);
  series.bind(1, source);
  if (series.step()) {
    const std::string blob = series.blob(0);
    internal::check_checksum(impl_->path, source, "series", blob, series.text(1));
    output.series = decode_series(blob);
  }
  return output;
}

bool JobQueue::import_result(std::int64_t job_id, const JobOutput& output) {
  check_output(impl_->path, job_id, output);
  const std::string series_blob = encode_series(output.series, kSeriesColumns);

  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  const double now = now_unix_s();
  Statement take(impl_->db,
                 "UPDATE jobs SET status = 'succeeded', progress = 1, finished_unix_s = ?1 "
                 "WHERE id = ?2 AND status = 'queued' RETURNING identity",
                 impl_->path);
  take.bind(1, now).bind(2, job_id);
  if (!take.step()) return false;
  const std::string identity = take.text(0);
  take.run();
  insert_output(impl_->db, impl_->path, job_id, identity, output, series_blob, now);
  transaction.commit();
  return true;
}

}  // namespace granudamp::results
