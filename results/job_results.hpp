#pragma once
// The store's results (Store::results()): what finished jobs wrote, read back one job at
// a time (its result.json, series, scalars, whole output) or a sweep at a time (the flat
// results table, the columns of a page that plots a sweep). A reused job answers with
// its source's. Every method is one transaction.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "results/records.hpp"
#include "results/store_part.hpp"

namespace granudamp::results {

class JobResults : public internal::StorePart {
 public:
  // A reused job answers with its source's result and series; no result: nullopt / {}.
  std::optional<std::string> result_json(std::int64_t job_id);
  std::vector<double> series(std::int64_t job_id);
  // The flat results table, with the columns of the SQL view `results_view` (the field
  // list, results/fields.hpp): one row per job, job_id, sweep_id, status, reused, the
  // scene fields as columns named by path with '.' -> '_', the result quantities,
  // wall_time_s; after them, one per swept path the list lacks (from the job's
  // parameters); last, where a job of the table failed, `error`: the failed job's stored
  // error (monostate for the others). Rows in expansion order. Each cell typed as the
  // store holds it (a field or quantity the list calls an integer is an integer). Read
  // by the same reader as sweep_columns, from job_parameters and result_scalars by their
  // keys, not through the view. sweep_id 0: all sweeps.
  struct Table {
    std::vector<std::string> columns;
    std::vector<std::vector<Cell>> rows;
  };
  Table results_table(std::int64_t sweep_id = 0);
  // The jobs of `sweep_id` with their swept parameters and the result scalars named in
  // `scalars`, column by column (store_sweep_columns.cpp): what a page that lists and
  // plots a whole sweep needs, read from the tables by their keys in one snapshot.
  SweepColumns sweep_columns(std::int64_t sweep_id, const std::vector<std::string>& scalars);
  // A scalar of a job's result by dotted name (a reused job answers with its source's);
  // nullopt if the job has no result or the result no such scalar.
  std::optional<double> result_scalar(std::int64_t job_id, const std::string& name);
  // A succeeded job's output (a reused job answers with its source's); nullopt if none.
  std::optional<JobOutput> job_output(std::int64_t job_id);

  // Every succeeded job that ran itself (not reused) and settled a bed (a settle key)
  // whose scene has `value_json` at `json_path` (SQLite's json_extract of the canonical
  // scene, e.g. "$.granules": the same text for the same field in canonical form), with its
  // scene, result and wall time, in job order. What a design map is checked against
  // (sweeper/design_curves/fast_path.hpp): the coupled runs of the bed it characterises.
  struct BedRun {
    std::int64_t job_id = 0;
    std::string scene_json, result_json;
    double wall_time_s = 0;
  };
  std::vector<BedRun> runs_where_scene(const std::string& json_path, const std::string& value_json);

 private:
  friend class Store;
  using StorePart::StorePart;
};

}  // namespace granudamp::results
