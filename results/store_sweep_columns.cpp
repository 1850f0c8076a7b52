// The store's one reader of a sweep's jobs (read_jobs), and the two tables made from it:
// Store::sweep_columns, a whole sweep for a page that lists and plots it (docs/api.md,
// GET /v1/sweeps/{id}/columns), and Store::results_table, the flat table of `granudamp
// results` and GET /v1/results with the columns of results_view (the field list). Three
// passes by key: the jobs by the index (sweep_id, job_index), their parameters and their
// scalars by the primary keys of job_parameters and result_scalars; no job's scene text
// is read. Numbers stay the REAL or INTEGER SQLite holds (records.hpp Cell).
#include <algorithm>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <vector>

#include "results/fields.hpp"
#include "results/store.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

namespace {

// The paths a reader is asked for: these, and with every_other also each other path the
// jobs have (after them, in the order of their sweep and position).
struct Paths {
  std::vector<std::string> wanted;
  bool every_other = false;
};

// The jobs of `sweep_id` (0: every sweep, by job id) with the values of `paths` and of
// the result scalars `scalars` (a reused job: its source's), in the caller's snapshot.
SweepColumns read_jobs(sqlite3* db, const std::string& where, std::int64_t sweep_id,
                       const Paths& paths, const std::vector<std::string>& scalars) {
  SweepColumns columns;
  const std::string selected = sweep_id == 0 ? "" : " WHERE j.sweep_id = ?1";
  Statement jobs(db,
                 "SELECT j.id, j.sweep_id, j.job_index, j.repeat, j.status, j.attempts, "
                 "j.reused_from, j.error, r.wall_time_s, " +
                     std::string(fields::warnings_sql()) +
                     " FROM jobs AS j LEFT JOIN results AS r "
                 "ON r.job_id = COALESCE(j.reused_from, j.id)" +
                     selected + (sweep_id == 0 ? " ORDER BY j.id" : " ORDER BY j.job_index"),
                 where);
  if (sweep_id != 0) jobs.bind(1, sweep_id);
  std::unordered_map<std::int64_t, std::size_t> row_of_job;
  while (jobs.step()) {
    row_of_job.emplace(jobs.integer(0), columns.job_id.size());
    columns.job_id.push_back(jobs.integer(0));
    columns.sweep_id.push_back(jobs.integer(1));
    columns.job_index.push_back(jobs.integer(2));
    columns.repeat.push_back(jobs.integer(3));
    columns.status.push_back(jobs.text(4));
    columns.attempts.push_back(jobs.integer(5));
    columns.reused_from.push_back(jobs.null(6) ? std::nullopt
                                               : std::optional<std::int64_t>(jobs.integer(6)));
    columns.error.push_back(jobs.null(7) ? std::nullopt : std::optional<std::string>(jobs.text(7)));
    columns.wall_time_s.push_back(jobs.null(8) ? std::nullopt
                                               : std::optional<double>(jobs.real(8)));
    columns.warnings.push_back(jobs.null(9) ? std::nullopt
                                            : std::optional<std::string>(jobs.text(9)));
  }
  const std::size_t n = columns.job_id.size();

  // The row of a job: the passes below meet the jobs in the order of the first (by the
  // same index), so the next row is tried before the map.
  std::size_t last_row = 0;
  const auto row_of = [&](std::int64_t job_id) {
    if (last_row < n && columns.job_id[last_row] == job_id) return last_row;
    if (last_row + 1 < n && columns.job_id[last_row + 1] == job_id) return ++last_row;
    return last_row = row_of_job.at(job_id);
  };

  // The parameters: one pass over the jobs' rows of job_parameters.
  std::unordered_map<std::string, std::size_t> column_of_path;
  for (const std::string& path : paths.wanted) {
    column_of_path.emplace(path, columns.parameters.size());
    columns.parameters.emplace_back(path, std::vector<std::optional<double>>(n));
  }
  // Where each other path first shows (sweep, position), to order them by.
  std::vector<std::pair<std::int64_t, std::int64_t>> first_seen;
  // The column of the path last met at each position (every job of a sweep has the same
  // paths at the same positions), or npos for a path not read.
  constexpr std::size_t kSkip = static_cast<std::size_t>(-1);
  std::vector<std::pair<std::string, std::size_t>> at_position;
  if (!paths.wanted.empty() || paths.every_other) {
    Statement parameters(db,
                         "SELECT p.job_id, p.path, p.value, j.sweep_id, p.position FROM jobs AS j "
                         "JOIN job_parameters AS p ON p.job_id = j.id" +
                             selected,
                         where);
    if (sweep_id != 0) parameters.bind(1, sweep_id);
    while (parameters.step()) {
      const std::string_view path = parameters.text_view(1);
      const std::pair<std::int64_t, std::int64_t> seen = {parameters.integer(3),
                                                          parameters.integer(4)};
      const auto position = static_cast<std::size_t>(std::max<std::int64_t>(0, seen.second));
      if (position >= at_position.size()) at_position.resize(position + 1, {"", kSkip});
      std::pair<std::string, std::size_t>& hint = at_position[position];
      if (hint.first != path || path.empty()) {
        hint.first = std::string(path);
        auto found = column_of_path.find(hint.first);
        if (found == column_of_path.end() && paths.every_other) {
          found = column_of_path.emplace(hint.first, columns.parameters.size()).first;
          columns.parameters.emplace_back(hint.first, std::vector<std::optional<double>>(n));
          first_seen.push_back(seen);
        }
        hint.second = found == column_of_path.end() ? kSkip : found->second;
      }
      if (hint.second == kSkip) continue;
      if (hint.second >= paths.wanted.size()) {
        auto& first = first_seen[hint.second - paths.wanted.size()];
        first = std::min(first, seen);
      }
      columns.parameters[hint.second].second[row_of(parameters.integer(0))] = parameters.real(2);
    }
  }
  if (!first_seen.empty()) {
    std::vector<std::size_t> order(first_seen.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return first_seen[a] < first_seen[b]; });
    std::vector<std::pair<std::string, std::vector<std::optional<double>>>> others;
    for (const std::size_t i : order)
      others.push_back(std::move(columns.parameters[paths.wanted.size() + i]));
    columns.parameters.resize(paths.wanted.size());
    for (auto& other : others) columns.parameters.push_back(std::move(other));
  }

  // The scalars asked for: a primary-key lookup of each name for each job.
  std::unordered_map<std::string, std::size_t> column_of_name;
  for (const std::string& name : scalars) {
    if (column_of_name.emplace(name, columns.scalars.size()).second)
      columns.scalars.emplace_back(name, std::vector<std::optional<double>>(n));
  }
  if (!columns.scalars.empty()) {
    std::string names = "s.name IN (";
    for (std::size_t i = 0; i < columns.scalars.size(); ++i) {
      names += i == 0 ? "?" : ", ?";
      names += std::to_string(i + 2);
    }
    names += ")";
    // The scalars of a job come in the order of the primary key (job_id, name).
    std::vector<std::pair<std::string, std::size_t>> sorted;
    for (const auto& [name, at] : column_of_name) sorted.emplace_back(name, at);
    std::sort(sorted.begin(), sorted.end());
    const auto read_values = [&](Statement& values, std::size_t row) {
      const std::string_view name = values.text_view(1);
      const auto it = std::lower_bound(sorted.begin(), sorted.end(), name,
                                       [](const std::pair<std::string, std::size_t>& a,
                                          std::string_view b) { return a.first < b; });
      if (it != sorted.end() && it->first == name)
        columns.scalars[it->second].second[row] = values.real(2);
    };
    const auto bind_names = [&](Statement& values) {
      for (std::size_t i = 0; i < columns.scalars.size(); ++i)
        values.bind(static_cast<int>(i + 2), columns.scalars[i].first);
    };
    // A job's own scalars, by the jobs' ids alone: the ids come from an index, so no job
    // row (whose scene text comes before reused_from) is read a second time.
    Statement own(db,
                  "SELECT s.job_id, s.name, s.value FROM jobs AS j JOIN result_scalars AS s "
                  "ON s.job_id = j.id AND " +
                      names + selected,
                  where);
    if (sweep_id != 0) own.bind(1, sweep_id);
    bind_names(own);
    last_row = 0;
    while (own.step()) {
      const std::size_t row = row_of(own.integer(0));
      if (!columns.reused_from[row]) read_values(own, row);
    }
    // A reused job's are its source's (a job of any sweep): one lookup each.
    Statement source(
        db,
        "SELECT s.job_id, s.name, s.value FROM result_scalars AS s WHERE s.job_id = ?1 "
        "AND " +
            names,
        where);
    for (std::size_t row = 0; row < n; ++row) {
      if (!columns.reused_from[row]) continue;
      source.reset();
      source.bind(1, *columns.reused_from[row]);
      bind_names(source);
      while (source.step()) read_values(source, row);
    }
  }
  return columns;
}

Cell cell_of(const std::optional<double>& value, fields::ColumnType type) {
  if (!value) return std::monostate{};
  if (type == fields::ColumnType::integer) return static_cast<std::int64_t>(*value);
  return *value;
}

}  // namespace

SweepColumns JobResults::sweep_columns(std::int64_t sweep_id,
                                       const std::vector<std::string>& scalars) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::read);  // one snapshot

  // The paths of job_parameters: every job of a sweep has the same ones (the swept axes
  // first, in their order, then the scene's other reported numbers: the sweeper's
  // kReportedPaths; SweepColumns::parameters says "swept" for short), so the first job's.
  Paths paths;
  Statement first(impl_->db,
                  "SELECT path FROM job_parameters WHERE job_id = (SELECT id FROM jobs WHERE "
                  "sweep_id = ?1 ORDER BY job_index LIMIT 1) ORDER BY position",
                  impl_->path);
  first.bind(1, sweep_id);
  while (first.step()) paths.wanted.push_back(first.text(0));
  SweepColumns columns = read_jobs(impl_->db, impl_->path, sweep_id, paths, scalars);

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

JobResults::Table JobResults::results_table(std::int64_t sweep_id) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::read);  // one snapshot

  // What the field list shows: its scene fields, then the swept paths it lacks; its
  // result quantities and the realised quantities its fields fall back to.
  Paths paths{{}, /*every_other=*/true};
  for (const fields::SceneField& f : fields::scene_fields()) paths.wanted.emplace_back(f.path);
  std::vector<std::string> scalars;
  for (const fields::ResultField& f : fields::result_fields()) scalars.emplace_back(f.name);
  for (const fields::SceneField& f : fields::scene_fields()) {
    if (f.fallback == fields::Fallback::realised) scalars.emplace_back(f.realised_as);
  }
  const SweepColumns c = read_jobs(impl_->db, impl_->path, sweep_id, paths, scalars);
  transaction.commit();

  Table table;
  table.columns = {"job_id", "sweep_id", "status", "reused"};
  for (const fields::SceneField& f : fields::scene_fields())
    table.columns.push_back(fields::column_of(f.path));
  for (const fields::ResultField& f : fields::result_fields()) table.columns.emplace_back(f.name);
  table.columns.emplace_back("wall_time_s");
  table.columns.emplace_back("warnings");
  const std::size_t listed = fields::scene_fields().size();
  for (std::size_t p = listed; p < c.parameters.size(); ++p) {
    const std::string& path = c.parameters[p].first;
    const std::string name = fields::column_of(path);
    const bool taken =
        std::find(table.columns.begin(), table.columns.end(), name) != table.columns.end();
    table.columns.push_back(taken ? path : name);  // a.b_c and a_b.c: keep both
  }
  const auto failed_with_error = [&c](std::size_t j) {
    return c.status[j] == "failed" && c.error[j].has_value();
  };
  bool any_error = false;
  for (std::size_t j = 0; j < c.job_id.size() && !any_error; ++j) any_error = failed_with_error(j);
  if (any_error) table.columns.emplace_back("error");

  const auto scalar = [&c](std::string_view name) -> const std::vector<std::optional<double>>& {
    for (const auto& [n, values] : c.scalars) {
      if (n == name) return values;
    }
    throw std::logic_error("results_table: a scalar it did not ask for");
  };
  table.rows.reserve(c.job_id.size());
  for (std::size_t j = 0; j < c.job_id.size(); ++j) {
    std::vector<Cell>& row = table.rows.emplace_back();
    row.reserve(table.columns.size());
    row.emplace_back(c.job_id[j]);
    row.emplace_back(c.sweep_id[j]);
    row.emplace_back(c.status[j]);
    row.emplace_back(std::int64_t{c.reused_from[j].has_value()});
    std::size_t p = 0;
    for (const fields::SceneField& f : fields::scene_fields()) {
      std::optional<double> value = c.parameters[p++].second[j];
      if (!value && f.fallback == fields::Fallback::realised) value = scalar(f.realised_as)[j];
      row.push_back(cell_of(value, f.type));
    }
    for (const fields::ResultField& f : fields::result_fields())
      row.push_back(cell_of(scalar(f.name)[j], f.type));
    row.push_back(cell_of(c.wall_time_s[j], fields::ColumnType::real));
    if (c.warnings[j]) {
      row.emplace_back(*c.warnings[j]);
    } else {
      row.emplace_back(std::monostate{});
    }
    for (; p < c.parameters.size(); ++p)
      row.push_back(cell_of(c.parameters[p].second[j], fields::ColumnType::real));
    if (any_error) {
      // The stored error of a failed job (the view has none: it shows what the scene and
      // the result say).
      if (failed_with_error(j)) {
        row.emplace_back(*c.error[j]);
      } else {
        row.emplace_back(std::monostate{});
      }
    }
  }
  return table;
}

}  // namespace granudamp::results
