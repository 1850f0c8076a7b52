// The field list (results/fields.hpp) against what really flows: real scenes run by the
// engine through the local worker pool into a real SQLite file, and every column of
// results_view checked against the scene and the result of the job it shows. Nothing here
// names a column by hand: the expected value of each column is read from the scene at the
// field's path, or from the result under the quantity's name, so a field renamed in the
// scene loader or the engine but not in the list (or the other way round) fails here.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "description_fixtures.hpp"
#include "results/fields.hpp"
#include "results/statement.hpp"
#include "results/store.hpp"
#include "sweeper/scheduling/scheduler.hpp"
#include "sweeper/sweeps/sweep.hpp"
#include "temp_dir_fixture.hpp"

namespace granudamp::results::fields {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const fs::path kQuick = fs::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes" / "quick.json";

class FieldList : public granudamp::testing::TempDirTest {
 protected:
  FieldList() : TempDirTest("granudamp_field_list_", "fields.sqlite") {}

  void run(const json& description) {
    const sweeper::Sweep sweep = sweeper::parse_sweep(description.dump(), dir_, "test sweep");
    std::vector<NewJob> records;
    for (sweeper::Job& job : sweeper::expand(sweep)) records.push_back(std::move(job.record));
    std::int64_t id = 0;
    {
      Store store(db_);
      id = store.queue().create_sweep(sweep.name, sweep.description_json, records);
    }
    sweeper::LocalScheduler scheduler;
    ASSERT_EQ(scheduler.run(db_, id, {}, {}), sweeper::RunEnd::finished);
  }
};

std::optional<double> number_at(const json& doc, std::string_view dotted) {
  std::string pointer = "/";
  pointer.append(dotted);  // appended: GCC 12 warns falsely (-Wrestrict) on "/" + std::string
  for (char& c : pointer) {
    if (c == '.') c = '/';
  }
  const json::json_pointer at(pointer);
  if (!doc.contains(at) || !doc.at(at).is_number()) return std::nullopt;
  return doc.at(at).get<double>();
}

// What results_view should show for `field`, from the job's scene and result alone. A
// derived field is checked against the closed form of docs/model.md "Excitation",
// a = A (2 pi f)^2, written here again on purpose (the list's own add_derived made the
// value), and where the engine reports the value it ran with, against that too.
std::optional<double> expected_scene_column(const SceneField& field, const json& scene,
                                            const json& result) {
  if (const std::optional<double> value = number_at(scene, field.path)) return value;
  const std::optional<double> f = number_at(scene, kFrequencyPath);
  const double w = f ? 2 * std::numbers::pi * *f : std::nan("");
  switch (field.fallback) {
    case Fallback::none:
      return std::nullopt;
    case Fallback::realised:
      return number_at(result, field.realised_as);
    case Fallback::derived: {
      const std::optional<double> other = number_at(scene, field.alternative);
      if (!other) return std::nullopt;
      if (field.path == "excitation.acceleration_m_s2") return *other * w * w;
      if (field.path == "excitation.amplitude_m") {
        const double amplitude_m = *other / w / w;
        if (const auto engine = number_at(result, field.realised_as)) {
          EXPECT_NEAR(*engine, amplitude_m, 1e-12 * amplitude_m)
              << "the engine's amplitude and the list's";
        }
        return amplitude_m;
      }
      ADD_FAILURE() << field.path << " is derived, and this test has no closed form for it";
      return std::nullopt;
    }
  }
  return std::nullopt;
}

// A number cell equal to `expected` to the last bits: a w^2 is computed in doubles here
// as in the list, so 1e-12 relative is ample; an integer field an integer cell.
void expect_column(const Cell& cell, const std::optional<double>& expected, ColumnType type,
                   const std::string& what) {
  if (!expected) {
    EXPECT_TRUE(std::holds_alternative<std::monostate>(cell)) << what << ": expected NULL";
    return;
  }
  if (type == ColumnType::integer) {
    ASSERT_TRUE(std::holds_alternative<std::int64_t>(cell)) << what << ": not an integer cell";
    EXPECT_EQ(static_cast<double>(std::get<std::int64_t>(cell)), *expected) << what;
    return;
  }
  ASSERT_TRUE(std::holds_alternative<double>(cell)) << what << ": not a REAL cell";
  EXPECT_NEAR(std::get<double>(cell), *expected, 1e-12 * std::max(1.0, std::abs(*expected)))
      << what;
}

TEST_F(FieldList, EveryViewColumnIsItsScenesFieldOrItsResultsQuantity) {
  // The closed form by displacement amplitude and by a zero fill ratio, at two
  // frequencies: acceleration derived from amplitude, fill ratio from the scene.
  run({{"name", "by amplitude"},
       {"scene",
        {{"kind", "damper"},
         {"excitation", {{"amplitude_m", 2e-6}}},
         {"granules", {{"fill_ratio", 0}, {"restitution", 0.5}}}}},
       {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", {100, 230}}}}}});
  // Four granules of the quick scene in the DEM: mass realised by the engine, the split of
  // the damping effect into mass and dissipation, steps.
  run({{"name", "tiny"},
       {"scene", kQuick.string()},
       {"set", granudamp::testing::tiny_dem_set(0.01)},
       {"axes", {{{"path", "excitation.acceleration_m_s2"}, {"values", {1.0}}}}}});

  Store store(db_);
  const JobResults::Table table = store.results().results_table(0);
  std::vector<std::string> columns = {"job_id", "sweep_id", "status", "reused"};
  for (const SceneField& f : scene_fields()) columns.push_back(column_of(f.path));
  for (const ResultField& f : result_fields()) columns.push_back(std::string(f.name));
  columns.push_back("wall_time_s");
  columns.push_back("warnings");
  ASSERT_EQ(table.columns, columns) << "the view is the field list, in its order";
  ASSERT_EQ(table.rows.size(), 3u);

  std::vector<int> seen(columns.size(), 0);  // rows with a value, per column
  for (const auto& row : table.rows) {
    const std::int64_t job_id = std::get<std::int64_t>(row[0]);
    const std::optional<JobRecord> job = store.queue().job(job_id);
    ASSERT_TRUE(job.has_value());
    ASSERT_EQ(job->status, JobStatus::succeeded) << job->error;
    const json scene = json::parse(job->scene_json);
    const json result = json::parse(store.results().result_json(job_id).value());
    for (std::size_t c = 0; c < columns.size(); ++c)
      seen[c] += !std::holds_alternative<std::monostate>(row[c]);

    std::size_t c = 4;
    for (const SceneField& f : scene_fields()) {
      expect_column(row[c++], expected_scene_column(f, scene, result), f.type,
                    "job " + std::to_string(job_id) + " " + std::string(f.path));
    }
    for (const ResultField& f : result_fields()) {
      expect_column(row[c++], number_at(result, f.name), f.type,
                    "job " + std::to_string(job_id) + " " + std::string(f.name));
    }
    expect_column(row[c++], number_at(result, "wall_time_s"), ColumnType::real, "wall_time_s");
    // The result's warnings, joined by "; " (NULL for none).
    std::string warnings;
    for (const json& w : result.at("warnings")) warnings += (warnings.empty() ? "" : "; ") + w.get<std::string>();
    EXPECT_EQ(row[c], warnings.empty() ? Cell{std::monostate{}} : Cell{warnings})
        << "job " << job_id << " warnings";
  }
  // A column that is NULL in every row would pass the comparisons above with a field
  // renamed on one side only: each one has a value somewhere.
  for (std::size_t c = 0; c < columns.size(); ++c) {
    EXPECT_GT(seen[c], 0) << columns[c] << " is NULL in every row";
  }

  // The SQL view, for the sqlite3 shell, is made from the same list and reads the same
  // tables: the same cells, of the same types, as the table the store's reader made.
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open_v2(db_.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  {
    const std::string where = db_;
    Statement view(raw, "SELECT * FROM results_view ORDER BY job_id", where);
    ASSERT_EQ(static_cast<std::size_t>(view.columns()), columns.size());
    std::size_t r = 0;
    while (view.step()) {
      for (int c = 0; c < view.columns(); ++c) {
        EXPECT_EQ(view.cell(c), table.rows.at(r).at(static_cast<std::size_t>(c)))
            << "row " << r << ", " << columns[static_cast<std::size_t>(c)];
      }
      ++r;
    }
    EXPECT_EQ(r, table.rows.size());
  }
  sqlite3_close(raw);
}

TEST_F(FieldList, FieldsWithARealisedValueNameResultQuantities) {
  // The realised names are result quantities of a real result, and the fields they
  // stand for are scene fields an override can set.
  run(granudamp::testing::zero_granule_sweep("bare", {230}));
  Store store(db_);
  const json result =
      json::parse(store.results().result_json(store.queue().jobs(1).at(0).job_id).value());
  int realised = 0;
  for (const SceneField& f : scene_fields()) {
    if (f.realised_as.empty()) continue;
    ++realised;
    EXPECT_TRUE(number_at(result, f.realised_as).has_value()) << f.realised_as;
  }
  EXPECT_EQ(realised, 3) << "mass, count and amplitude";
}

}  // namespace
}  // namespace granudamp::results::fields
