// The results of finished jobs (results/job_results.hpp), one job or one table at a time;
// a sweep's columns are in store_sweep_columns.cpp, whole outputs in store_transfer.cpp.
#include <algorithm>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "results/fields.hpp"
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

JobResults::Table JobResults::results_table(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path,
                          Transaction::read);  // one snapshot for both queries
  Table table;
  std::unordered_map<std::int64_t, std::size_t> row_of_job;
  Statement view(impl_->db,
                 "SELECT * FROM results_view WHERE ?1 = 0 OR sweep_id = ?1 ORDER BY job_id",
                 impl_->path);
  view.bind(1, sweep_id);
  for (int column = 0; column < view.columns(); ++column)
    table.columns.push_back(view.name(column));
  while (view.step()) {
    row_of_job[view.integer(0)] = table.rows.size();
    auto& row = table.rows.emplace_back();
    for (int column = 0; column < view.columns(); ++column) row.push_back(view.display(column));
  }

  // Swept paths the view has no column for, in the order of the axes.
  Statement parameters(impl_->db,
                       "SELECT p.job_id, p.path, p.value FROM job_parameters AS p "
                       "JOIN jobs AS j ON j.id = p.job_id WHERE ?1 = 0 OR j.sweep_id = ?1 "
                       "ORDER BY j.sweep_id, p.position, p.job_id",
                       impl_->path);
  parameters.bind(1, sweep_id);
  std::unordered_map<std::string, std::size_t> column_of_path;
  const std::size_t view_columns = table.columns.size();
  while (parameters.step()) {
    const std::string path = parameters.text(1);
    auto found = column_of_path.find(path);
    if (found == column_of_path.end()) {
      std::string name = path;
      std::replace(name.begin(), name.end(), '.', '_');
      const auto begin = table.columns.begin(), end = table.columns.end();
      if (std::find(begin, begin + static_cast<std::ptrdiff_t>(view_columns), name) !=
          begin + static_cast<std::ptrdiff_t>(view_columns)) {
        continue;  // the view has it, from the scene
      }
      if (std::find(begin, end, name) != end) name = path;  // a.b_c and a_b.c: keep both
      found = column_of_path.emplace(path, table.columns.size()).first;
      table.columns.push_back(name);
      for (auto& row : table.rows) row.emplace_back();
    }
    table.rows[row_of_job.at(parameters.integer(0))][found->second] =
        round_trip_text(parameters.real(2));
  }

  // The stored errors of the failed jobs, as a last column only where there is one (the
  // view has none: it shows what the scene and the result say).
  Statement errors(impl_->db,
                   "SELECT id, error FROM jobs WHERE (?1 = 0 OR sweep_id = ?1) "
                   "AND status = 'failed' AND error IS NOT NULL ORDER BY id",
                   impl_->path);
  errors.bind(1, sweep_id);
  std::optional<std::size_t> error_column;
  while (errors.step()) {
    if (!error_column) {
      error_column = table.columns.size();
      table.columns.push_back("error");
      for (auto& row : table.rows) row.emplace_back();
    }
    table.rows[row_of_job.at(errors.integer(0))][*error_column] = errors.text(1);
  }
  transaction.commit();
  return table;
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
