// The results of finished jobs (results/job_results.hpp), one job at a time; a sweep's
// columns and the results table are in store_sweep_columns.cpp, whole outputs in
// store_transfer.cpp.
#include <optional>
#include <string>
#include <vector>

#include "results/series_codec.hpp"
#include "results/store.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

std::optional<std::string> JobResults::result_json(std::int64_t job_id) {
  std::lock_guard lock(impl_->mutex);
  Statement result(
      impl_->db,
      "SELECT r.result_json, r.result_sha256, r.job_id FROM jobs AS j JOIN results AS r "
      "ON r.job_id = COALESCE(j.reused_from, j.id) WHERE j.id = ?1",
      impl_->path);
  result.bind(1, job_id);
  if (!result.step()) return std::nullopt;
  std::string text = result.text(0);
  internal::check_checksum(impl_->path, result.integer(2), "result", text, result.text(1));
  return text;
}

std::vector<JobResults::BedRun> JobResults::runs_where_scene(const std::string& json_path,
                                                             const std::string& value_json) {
  std::lock_guard lock(impl_->mutex);
  Statement runs(impl_->db,
                 "SELECT j.id, j.scene_json, r.result_json, r.result_sha256, r.wall_time_s "
                 "FROM jobs AS j JOIN results AS r ON r.job_id = j.id "
                 "WHERE j.status = 'succeeded' AND j.reused = 0 AND j.settle_key IS NOT NULL "
                 "AND j.settle_key <> '' AND json_extract(j.scene_json, ?1) = json(?2) "
                 "ORDER BY j.id",
                 impl_->path);
  runs.bind(1, json_path).bind(2, value_json);
  std::vector<BedRun> out;
  while (runs.step()) {
    BedRun run;
    run.job_id = runs.integer(0);
    run.scene_json = runs.text(1);
    run.result_json = runs.text(2);
    internal::check_checksum(impl_->path, run.job_id, "result", run.result_json, runs.text(3));
    run.wall_time_s = runs.real(4);
    out.push_back(std::move(run));
  }
  return out;
}

std::vector<double> JobResults::series(std::int64_t job_id) {
  std::lock_guard lock(impl_->mutex);
  Statement series(impl_->db,
                   "SELECT s.blob, s.blob_sha256, s.job_id FROM jobs AS j JOIN series AS s "
                   "ON s.job_id = COALESCE(j.reused_from, j.id) WHERE j.id = ?1",
                   impl_->path);
  series.bind(1, job_id);
  if (!series.step()) return {};
  const std::string blob = series.blob(0);
  internal::check_checksum(impl_->path, series.integer(2), "series", blob, series.text(1));
  return decode_series(blob);
}

std::optional<double> JobResults::result_scalar(std::int64_t job_id, const std::string& name) {
  std::lock_guard lock(impl_->mutex);
  Statement row(impl_->db,
                "SELECT s.value FROM jobs AS j JOIN result_scalars AS s "
                "ON s.job_id = COALESCE(j.reused_from, j.id) AND s.name = ?2 WHERE j.id = ?1",
                impl_->path);
  row.bind(1, job_id).bind(2, name);
  if (!row.step()) return std::nullopt;
  return row.real(0);
}

}  // namespace granudamp::results
