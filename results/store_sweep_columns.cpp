// Store::sweep_columns: a whole sweep for a page that lists and plots it (docs/api.md,
// GET /v1/sweeps/{id}/columns): one pass over the sweep's jobs by the index (sweep_id,
// job_index), the parameters and scalars looked up by their primary keys.
#include <string>
#include <vector>

#include "results/store.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

SweepColumns JobResults::sweep_columns(std::int64_t sweep_id,
                                       const std::vector<std::string>& scalars) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::read);  // one snapshot
  SweepColumns columns;

  // The paths of job_parameters: every job of a sweep has the same ones (the swept axes
  // first, in their order, then the scene's other reported numbers: the sweeper's
  // kReportedPaths; SweepColumns::parameters says "swept" for short), so the first job's.
  Statement paths(impl_->db,
                  "SELECT path FROM job_parameters WHERE job_id = (SELECT id FROM jobs WHERE "
                  "sweep_id = ?1 ORDER BY job_index LIMIT 1) ORDER BY position",
                  impl_->path);
  paths.bind(1, sweep_id);
  while (paths.step())
    columns.parameters.emplace_back(paths.text(0), std::vector<std::optional<double>>{});
  for (const std::string& name : scalars) {
    columns.scalars.emplace_back(name, std::vector<std::optional<double>>{});
  }

  // One pass over the sweep's jobs; each parameter and scalar a primary-key lookup of its
  // own join (a job row holds its scene, so walking the jobs once per column costs more).
  std::string sql =
      "SELECT j.id, j.job_index, j.repeat, j.status, j.attempts, j.reused_from, j.error, "
      "r.wall_time_s";
  // Built with += only: GCC 12 warns falsely (-Wrestrict) on "literal" + std::string.
  std::string joins;
  int parameter = 2;
  const auto join = [&](const char* table, char alias, std::size_t i, const char* key,
                        const char* on) {
    std::string name(1, alias);
    name += std::to_string(i);
    sql += ", ";
    sql += name;
    sql += ".value";
    joins += " LEFT JOIN ";
    joins += table;
    joins += " AS ";
    joins += name;
    joins += " ON ";
    joins += name;
    joins += ".job_id = ";
    joins += on;
    joins += " AND ";
    joins += name;
    joins += key;
    joins += std::to_string(parameter++);
  };
  for (std::size_t i = 0; i < columns.parameters.size(); ++i) {
    join("job_parameters", 'p', i, ".path = ?", "j.id");
  }
  for (std::size_t i = 0; i < columns.scalars.size(); ++i) {
    join("result_scalars", 's', i, ".name = ?", "j.source_id");
  }
  sql +=
      " FROM (SELECT *, COALESCE(reused_from, id) AS source_id FROM jobs WHERE sweep_id = ?1)"
      " AS j LEFT JOIN results AS r ON r.job_id = j.source_id";
  sql += joins;
  sql += " ORDER BY j.job_index";
  Statement jobs(impl_->db, sql, impl_->path);
  jobs.bind(1, sweep_id);
  parameter = 2;
  for (const auto& [path, values] : columns.parameters) jobs.bind(parameter++, path);
  for (const auto& [name, values] : columns.scalars) jobs.bind(parameter++, name);
  const auto real_or_null = [&jobs](int column) {
    return jobs.null(column) ? std::nullopt : std::optional<double>(jobs.real(column));
  };
  while (jobs.step()) {
    columns.job_id.push_back(jobs.integer(0));
    columns.job_index.push_back(jobs.integer(1));
    columns.repeat.push_back(jobs.integer(2));
    columns.status.push_back(jobs.text(3));
    columns.attempts.push_back(jobs.integer(4));
    columns.reused_from.push_back(jobs.null(5) ? std::nullopt
                                               : std::optional<std::int64_t>(jobs.integer(5)));
    columns.error.push_back(jobs.null(6) ? std::nullopt : std::optional<std::string>(jobs.text(6)));
    columns.wall_time_s.push_back(real_or_null(7));
    int column = 8;
    for (auto& [path, values] : columns.parameters) values.push_back(real_or_null(column++));
    for (auto& [name, values] : columns.scalars) values.push_back(real_or_null(column++));
  }

  // The names of one result (the first): a scan of every result's names would cost more
  // than the rest of this together, and one engine writes the same names for every job.
  Statement names(impl_->db,
                  "SELECT name FROM result_scalars WHERE job_id = (SELECT COALESCE(reused_from, "
                  "id) FROM jobs WHERE status = 'succeeded' AND sweep_id = ?1 "
                  "ORDER BY job_index LIMIT 1) ORDER BY name",
                  impl_->path);
  names.bind(1, sweep_id);
  while (names.step()) columns.scalar_names.push_back(names.text(0));
  return columns;
}

}  // namespace granudamp::results
