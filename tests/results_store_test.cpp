// The results store (results/store.hpp, docs/results.md) on real SQLite files in a scratch
// directory: migrations, atomic claims under contention, leases, reuse by identity, resume,
// cancellation, the series codec, the results view, and a kill -9 in the middle of writes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "results/digest.hpp"
#include "results/series_codec.hpp"
#include "results/store.hpp"

namespace granudamp::results {
namespace {

namespace fs = std::filesystem;
using std::chrono::duration;
using Row = std::vector<std::optional<std::string>>;

// A directory of its own for each test, removed afterwards.
class Scratch {
 public:
  Scratch() {
    const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("granudamp-" + std::string(test->test_suite_name()) + "-" +
                                        test->name() + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~Scratch() {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  std::string file(const std::string& name = "store.sqlite") const {
    return (dir_ / name).string();
  }

 private:
  fs::path dir_;
};

// A plain connection, as the sqlite3 shell has one: no Store, no pragmas.
class RawDb {
 public:
  explicit RawDb(const std::string& file) {
    if (sqlite3_open(file.c_str(), &db_) != SQLITE_OK)
      throw std::runtime_error(sqlite3_errmsg(db_));
  }
  ~RawDb() { sqlite3_close(db_); }
  RawDb(const RawDb&) = delete;
  RawDb& operator=(const RawDb&) = delete;
  void exec(const std::string& sql) {
    char* message = nullptr;
    if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &message) != SQLITE_OK) {
      const std::string text = message ? message : "?";
      sqlite3_free(message);
      throw std::runtime_error(text + " in: " + sql);
    }
  }
  // Every row as text, "NULL" for NULL.
  std::vector<std::vector<std::string>> rows(const std::string& sql) {
    sqlite3_stmt* statement = nullptr;
    if (sqlite3_prepare_v2(db_, sql.c_str(), -1, &statement, nullptr) != SQLITE_OK) {
      throw std::runtime_error(std::string(sqlite3_errmsg(db_)) + " in: " + sql);
    }
    std::vector<std::vector<std::string>> rows;
    while (sqlite3_step(statement) == SQLITE_ROW) {
      auto& row = rows.emplace_back();
      for (int i = 0; i < sqlite3_column_count(statement); ++i) {
        const auto* text = sqlite3_column_text(statement, i);
        row.push_back(text ? reinterpret_cast<const char*>(text) : "NULL");
      }
    }
    sqlite3_finalize(statement);
    return rows;
  }
  std::string value(const std::string& sql) { return rows(sql).at(0).at(0); }
  sqlite3* handle() { return db_; }

 private:
  sqlite3* db_ = nullptr;
};

std::string text(double value) {
  char buffer[32];
  const auto end = std::to_chars(buffer, buffer + sizeof buffer, value).ptr;
  return std::string(buffer, end);
}

std::string file_bytes(const std::string& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  return bytes.str();
}

std::vector<std::uint64_t> bits_of(const std::vector<double>& values) {
  std::vector<std::uint64_t> bits;
  for (double v : values) bits.push_back(std::bit_cast<std::uint64_t>(v));
  return bits;
}

// A damper scene in canonical form (sorted keys), with the fields the view reads.
std::string scene_json(double mass_kg, double acceleration_m_s2, int seed = 1) {
  return R"({"excitation":{"acceleration_m_s2":)" + text(acceleration_m_s2) +
         R"(,"frequency_Hz":230.0},"granules":{"diameter_m":0.006,"friction_granule":0.3,)"
         R"("friction_wall":0.25,"mass_kg":)" +
         text(mass_kg) + R"(},"kind":"damper","link":{"length_m":0.3},"numerics":{"seed":)" +
         std::to_string(seed) + "}}";
}

NewJob job_for(const std::string& scene,
               std::vector<std::pair<std::string, double>> parameters = {}) {
  NewJob job;
  job.identity = sha256_hex(scene);
  job.scene_json = scene;
  job.settle_key = "settle-" + job.identity.substr(0, 8);
  job.parameters = std::move(parameters);
  return job;
}

// `count` jobs over granule mass, each its own scene.
std::vector<NewJob> mass_jobs(int count, double acceleration_m_s2 = 1.0) {
  std::vector<NewJob> jobs;
  for (int i = 0; i < count; ++i) {
    const double mass_kg = 0.05 * (i + 1);
    jobs.push_back(
        job_for(scene_json(mass_kg, acceleration_m_s2), {{"granules.mass_kg", mass_kg}}));
  }
  return jobs;
}

// A link response sampled every 0.1 ms: displacements, a floor force that touches zero,
// no ceiling force, a wall force.
std::vector<double> sample_series(std::size_t samples) {
  std::vector<double> series;
  for (std::size_t i = 0; i < samples; ++i) {
    const double t = 1e-4 * static_cast<double>(i + 1);
    const double phase = 2 * std::numbers::pi * 230.0 * t;
    series.insert(series.end(),
                  {t, 3.8e-6 * std::sin(phase + 0.3), 4.79e-7 * std::sin(phase),
                   i % 3 ? 0.0 : 0.03 * std::cos(phase), 0.0, 0.2 * (1 + std::sin(phase))});
  }
  return series;
}

JobOutput output_with(double transmissibility_dB, std::size_t samples = 50) {
  JobOutput output;
  output.result_json = R"({"transmissibility_dB":)" + text(transmissibility_dB) + "}";
  output.scalars = {{"transmissibility_dB", transmissibility_dB},
                    {"bare_transmissibility_dB", 19.8},
                    {"damping_effect_dB", 19.8 - transmissibility_dB},
                    {"rigid_mass_transmissibility_dB", 17.9},
                    {"rigid_mass_damping_effect_dB", 19.8 - 17.9},
                    {"dissipative_damping_effect_dB", 17.9 - transmissibility_dB},
                    {"steps", 168780},
                    {"granule_mass_kg", 0.1005},
                    {"granule_count", 78},
                    {"energy.dissipated_normal_J", 0.0025}};
  output.series = sample_series(samples);
  output.wall_time_s = 2.5;
  return output;
}

std::size_t column_of(const JobResults::Table& table, const std::string& name) {
  const auto found = std::find(table.columns.begin(), table.columns.end(), name);
  if (found == table.columns.end()) throw std::runtime_error("no column " + name);
  return static_cast<std::size_t>(found - table.columns.begin());
}

Cell cell(const JobResults::Table& table, std::size_t row, const std::string& name) {
  return table.rows.at(row).at(column_of(table, name));
}

// Cells as the store types them.
Cell real(double value) {
  return value;
}
Cell integer(std::int64_t value) {
  return value;
}
Cell words(const std::string& value) {
  return value;
}
const Cell kNull = std::monostate{};

void sleep_s(double seconds) {
  std::this_thread::sleep_for(duration<double>(seconds));
}

// ---------------------------------------------------------------------------------------
// Migrations

// Version 1 exactly as it shipped (results/schema.cpp, step 1). Frozen here on purpose:
// files made by that version exist, so editing step 1 instead of adding a step fails here.
constexpr const char* kVersion1Schema = R"sql(
CREATE TABLE sweeps (
  id               INTEGER PRIMARY KEY,
  name             TEXT NOT NULL CHECK (name <> ''),
  description_json TEXT NOT NULL
                   CONSTRAINT description_json_is_json CHECK (json_valid(description_json)),
  description_hash TEXT NOT NULL,
  created_unix_s   REAL NOT NULL,
  cancelled        INTEGER NOT NULL DEFAULT 0 CHECK (cancelled IN (0, 1)),
  UNIQUE (name, description_hash)
);
CREATE TABLE jobs (
  id                   INTEGER PRIMARY KEY,
  sweep_id             INTEGER NOT NULL REFERENCES sweeps (id) ON DELETE CASCADE,
  job_index            INTEGER NOT NULL,
  repeat               INTEGER NOT NULL DEFAULT 0,
  identity             TEXT NOT NULL CHECK (identity <> ''),
  scene_json           TEXT NOT NULL CONSTRAINT scene_json_is_json CHECK (json_valid(scene_json)),
  settle_key           TEXT,
  status               TEXT NOT NULL DEFAULT 'queued'
                       CHECK (status IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
  attempts             INTEGER NOT NULL DEFAULT 0 CHECK (attempts >= 0),
  progress             REAL NOT NULL DEFAULT 0 CHECK (progress BETWEEN 0 AND 1),
  reused               INTEGER NOT NULL DEFAULT 0 CHECK (reused IN (0, 1)),
  reused_from          INTEGER REFERENCES jobs (id),
  error                TEXT,
  worker               TEXT,
  lease_expires_unix_s REAL,
  queued_unix_s        REAL NOT NULL,
  started_unix_s       REAL,
  finished_unix_s      REAL,
  UNIQUE (sweep_id, job_index),
  CONSTRAINT reused_has_source CHECK ((reused = 1) = (reused_from IS NOT NULL)),
  CONSTRAINT running_has_lease
    CHECK (status <> 'running' OR (worker IS NOT NULL AND lease_expires_unix_s IS NOT NULL))
);
CREATE INDEX jobs_by_status ON jobs (status, sweep_id, job_index);
CREATE INDEX jobs_by_identity ON jobs (identity, status);
CREATE INDEX jobs_by_reused_from ON jobs (reused_from) WHERE reused_from IS NOT NULL;
CREATE TABLE job_parameters (
  job_id   INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  path     TEXT NOT NULL,
  position INTEGER NOT NULL,
  value    REAL NOT NULL,
  PRIMARY KEY (job_id, path)
) WITHOUT ROWID;
CREATE TABLE results (
  job_id      INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  result_json TEXT NOT NULL,
  wall_time_s REAL NOT NULL
);
CREATE TABLE result_scalars (
  job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
  name   TEXT NOT NULL,
  value  REAL NOT NULL,
  PRIMARY KEY (job_id, name)
) WITHOUT ROWID;
CREATE TABLE series (
  job_id INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
  blob   BLOB NOT NULL
);
CREATE TABLE settled_beds (
  settle_key     TEXT PRIMARY KEY,
  blob           BLOB NOT NULL,
  created_unix_s REAL NOT NULL
);
PRAGMA user_version = 1;
)sql";

// Tables and indexes by name, their SQL without comments and with whitespace collapsed.
std::map<std::string, std::string> tables_and_indexes(const std::string& file) {
  std::map<std::string, std::string> schema;
  for (const auto& row : RawDb(file).rows("SELECT name, sql FROM sqlite_schema WHERE type IN "
                                          "('table', 'index') AND sql NOT NULL")) {
    std::string sql, normal;
    std::istringstream lines(row[1]);
    for (std::string line; std::getline(lines, line);) sql += line.substr(0, line.find("--")) + ' ';
    for (char c : sql) {
      if (!std::isspace(static_cast<unsigned char>(c))) {
        normal += c;
      } else if (!normal.empty() && normal.back() != ' ') {
        normal += ' ';
      }
    }
    while (!normal.empty() && normal.back() == ' ') normal.pop_back();
    schema[row[0]] = normal;
  }
  return schema;
}

TEST(StoreMigration, FreshFileReachesTheCurrentVersionInWalMode) {
  Scratch scratch;
  { Store store(scratch.file()); }
  RawDb raw(scratch.file());
  EXPECT_EQ(raw.value("PRAGMA user_version"), std::to_string(Store::schema_version()));
  // 5: slurm_tasks; 6: results_view with the mass/dissipation split; 7: the per-result
  // checksum; 8: results_view made from the field list; 9: jobs.predicted_cpu_s;
  // 10: checkpoints; 11: results.warnings; 12: an optimisation evaluation's uncertainty,
  // fidelity, repeats, stage and planned CPU time; 13: design_maps and design_map_points
  EXPECT_EQ(Store::schema_version(), 13);
  EXPECT_FALSE(raw.rows("SELECT 1 FROM sqlite_master WHERE name = 'design_maps'").empty());
  EXPECT_FALSE(raw.rows("SELECT 1 FROM sqlite_master WHERE name = 'design_map_points'").empty());
  for (const char* column : {"uncertainty", "fidelity", "repeats", "stage", "planned_cpu_s"}) {
    EXPECT_FALSE(raw.rows(std::string("SELECT 1 FROM pragma_table_info('optimisation_iterations') "
                                      "WHERE name = '") +
                          column + "'")
                     .empty())
        << column;
  }
  EXPECT_FALSE(
      raw.rows("SELECT 1 FROM pragma_table_info('jobs') WHERE name = 'predicted_cpu_s'").empty());
  EXPECT_FALSE(
      raw.rows("SELECT 1 FROM pragma_table_info('results') WHERE name = 'warnings'").empty());
  EXPECT_EQ(raw.value("PRAGMA journal_mode"), "wal");
  const auto objects =
      raw.rows("SELECT name FROM sqlite_schema WHERE type IN ('table', 'view') ORDER BY name");
  std::set<std::string> names;
  for (const auto& row : objects) names.insert(row[0]);
  for (const char* expected : {"sweeps", "jobs", "job_parameters", "results", "result_scalars",
                               "series", "settled_beds", "checkpoints", "results_view"}) {
    EXPECT_TRUE(names.count(expected)) << expected;
  }
}

TEST(StoreMigration, Version1FileMadeByHandIsMigratedWithItsDataKept) {
  Scratch scratch;
  const std::vector<double> series = sample_series(20);
  {
    RawDb raw(scratch.file());
    raw.exec(kVersion1Schema);
    raw.exec(
        "INSERT INTO sweeps VALUES (1, 'old', '{\"axes\":[]}', 'hash', 1.7e9, 0);"
        "INSERT INTO jobs (id, sweep_id, job_index, identity, scene_json, status, attempts, "
        "  progress, worker, queued_unix_s, started_unix_s, finished_unix_s) VALUES "
        "  (1, 1, 0, 'id-a', '" +
        scene_json(0.75, 1.0) +
        "', 'succeeded', 1, 1, 'w', 1.7e9, "
        "   1.7e9, 1.7e9),"
        "  (2, 1, 1, 'id-b', '" +
        scene_json(1.45, 1.0) +
        "', 'queued', 0, 0, NULL, 1.7e9, "
        "   NULL, NULL);"
        "INSERT INTO job_parameters VALUES (1, 'granules.mass_kg', 0, 0.75), "
        "  (2, 'granules.mass_kg', 0, 1.45);"
        "INSERT INTO results VALUES (1, '{\"transmissibility_dB\":12.5}', 3.25);"
        "INSERT INTO result_scalars VALUES (1, 'transmissibility_dB', 12.5), "
        "  (1, 'damping_effect_dB', 7.3);"
        "INSERT INTO settled_beds VALUES ('bed', x'00ff00', 1.7e9);");
    sqlite3_stmt* insert = nullptr;
    sqlite3_prepare_v2(raw.handle(), "INSERT INTO series VALUES (1, ?1)", -1, &insert, nullptr);
    const std::string blob = encode_series(series, 6);
    sqlite3_bind_blob(insert, 1, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
    ASSERT_EQ(sqlite3_step(insert), SQLITE_DONE);
    sqlite3_finalize(insert);
    ASSERT_EQ(raw.value("PRAGMA user_version"), "1");
  }

  Store store(scratch.file());
  EXPECT_EQ(RawDb(scratch.file()).value("PRAGMA user_version"),
            std::to_string(Store::schema_version()));
  const auto jobs = store.queue().jobs(1);
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(jobs[0].identity, "id-a");
  EXPECT_EQ(jobs[0].status, JobStatus::succeeded);
  EXPECT_EQ(jobs[1].status, JobStatus::queued);
  EXPECT_EQ(store.results().result_json(1), "{\"transmissibility_dB\":12.5}");
  EXPECT_EQ(bits_of(store.results().series(1)), bits_of(series));
  EXPECT_EQ(store.settled_beds().find("bed"), std::string("\0\xff\0", 3));
  // The view that version 2 added sees the old rows.
  const JobResults::Table table = store.results().results_table(1);
  ASSERT_EQ(table.rows.size(), 2u);
  EXPECT_EQ(cell(table, 0, "granules_mass_kg"), real(0.75));
  EXPECT_EQ(cell(table, 0, "transmissibility_dB"), real(12.5));
  EXPECT_EQ(cell(table, 0, "wall_time_s"), real(3.25));
  EXPECT_EQ(cell(table, 1, "transmissibility_dB"), kNull);
  EXPECT_EQ(cell(table, 0, "warnings"), kNull) << "version 11 filled an old result's as none";
  // And the old queued job can be run.
  const auto claimed = store.queue().claim_job("w2", 60);
  ASSERT_TRUE(claimed);
  EXPECT_EQ(claimed->job_id, 2);

  // Step 1 still makes what version 1 files hold: it was not edited in place.
  { Store fresh(scratch.file("fresh.sqlite")); }
  EXPECT_EQ(tables_and_indexes(scratch.file()), tables_and_indexes(scratch.file("fresh.sqlite")));
}

TEST(StoreMigration, FileFromANewerVersionIsRefusedAndLeftUntouched) {
  Scratch scratch;
  const int newer = Store::schema_version() + 1;
  {
    RawDb raw(scratch.file());
    raw.exec(
        "CREATE TABLE sweeps (id INTEGER PRIMARY KEY, future TEXT);"
        "INSERT INTO sweeps VALUES (1, 'kept');"
        "PRAGMA user_version = " +
        std::to_string(newer));
  }
  const std::string before = file_bytes(scratch.file());
  try {
    Store store(scratch.file());
    FAIL() << "a version " << newer << " file was opened";
  } catch (const StoreError& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(scratch.file()), std::string::npos) << message;
    EXPECT_NE(message.find("schema version " + std::to_string(newer) + " is newer"),
              std::string::npos)
        << message;
  }
  EXPECT_EQ(file_bytes(scratch.file()), before);
  EXPECT_FALSE(fs::exists(scratch.file() + "-wal"));
  EXPECT_EQ(RawDb(scratch.file()).value("PRAGMA journal_mode"), "delete");
}

TEST(StoreMigration, OtherSqliteFilesAndNonDatabasesAreRefused) {
  Scratch scratch;
  {
    RawDb raw(scratch.file("notes.sqlite"));
    raw.exec("CREATE TABLE notes (text TEXT)");
  }
  const std::string before = file_bytes(scratch.file("notes.sqlite"));
  EXPECT_THROW(Store{scratch.file("notes.sqlite")}, StoreError);
  EXPECT_EQ(file_bytes(scratch.file("notes.sqlite")), before);

  std::ofstream(scratch.file("text.sqlite"))
      << "not a database, but long enough to have a header\n";
  try {
    Store store(scratch.file("text.sqlite"));
    FAIL() << "a text file was opened as a store";
  } catch (const StoreError& error) {
    EXPECT_NE(std::string(error.what()).find("text.sqlite"), std::string::npos) << error.what();
  }
}

TEST(StoreMigration, ConcurrentOpensOfAFreshFileAllSucceed) {
  Scratch scratch;
  std::vector<std::thread> threads;
  std::vector<std::string> errors(4);
  for (std::size_t i = 0; i < errors.size(); ++i) {
    threads.emplace_back([&, i] {
      try {
        Store store(scratch.file());
        store.queue().counts(0);
      } catch (const std::exception& error) {
        errors[i] = error.what();
      }
    });
  }
  for (auto& thread : threads) thread.join();
  for (const auto& error : errors) EXPECT_EQ(error, "");
  EXPECT_EQ(RawDb(scratch.file()).value("PRAGMA user_version"),
            std::to_string(Store::schema_version()));
}

// ---------------------------------------------------------------------------------------
// Claims and leases

TEST(StoreClaim, ConcurrentClaimsHandOutEveryJobExactlyOnce) {
  Scratch scratch;
  constexpr int kJobs = 80, kThreads = 4;
  std::int64_t sweep = 0;
  {
    Store store(scratch.file());
    sweep = store.queue().create_sweep("race", "{}", mass_jobs(kJobs));
  }
  std::vector<std::vector<std::int64_t>> claimed(kThreads);
  std::vector<std::string> errors(kThreads);
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t) {
    threads.emplace_back([&, t] {
      try {
        Store store(scratch.file());
        const std::string worker = "worker-" + std::to_string(t);
        while (auto job = store.queue().claim_job(worker, 60, sweep)) {
          claimed[t].push_back(job->job_id);
          if (!store.queue().finish_job(job->job_id, worker, output_with(10)))
            errors[t] = "lost a lease";
        }
      } catch (const std::exception& error) {
        errors[t] = error.what();
      }
    });
  }
  for (auto& thread : threads) thread.join();
  for (const auto& error : errors) EXPECT_EQ(error, "");

  std::multiset<std::int64_t> all;
  for (const auto& ids : claimed) all.insert(ids.begin(), ids.end());
  Store store(scratch.file());
  std::multiset<std::int64_t> expected;
  for (const auto& job : store.queue().jobs(sweep)) {
    expected.insert(job.job_id);
    EXPECT_EQ(job.attempts, 1) << "job " << job.job_id;
  }
  EXPECT_EQ(all, expected);  // each job exactly once: no duplicate, none left out
  EXPECT_EQ(store.queue().counts(sweep).succeeded, kJobs);
}

// The time left weighs a job by its predicted CPU time: a sweep of a 10 s, a 90 s and an
// unpredicted job (which counts as their mean, 50 s) has 150 s of work; half of the first
// done is 5 s done and 145 s left; the first finished is 10 s done. Hand values.
TEST(StoreState, WorkIsCountedInPredictedCpuSeconds) {
  Scratch scratch;
  Store store(scratch.file());
  std::vector<NewJob> jobs = mass_jobs(3);
  jobs[0].predicted_cpu_s = 10;
  jobs[1].predicted_cpu_s = 90;
  const auto sweep = store.queue().create_sweep("weighed", "{}", jobs);
  results::SweepState state = store.queue().sweep_state(sweep);
  EXPECT_DOUBLE_EQ(state.done_cpu_s(), 0);
  EXPECT_DOUBLE_EQ(state.left_cpu_s, 150);

  const auto first = store.queue().claim_job("w", 30, sweep);
  ASSERT_TRUE(first);
  ASSERT_TRUE(store.queue().renew_lease(first->job_id, "w", 30, 0.5));
  state = store.queue().sweep_state(sweep);
  EXPECT_DOUBLE_EQ(state.running_done_cpu_s, 5);
  EXPECT_DOUBLE_EQ(state.left_cpu_s, 145);

  ASSERT_TRUE(store.queue().finish_job(first->job_id, "w", output_with(10)));
  state = store.queue().sweep_state(sweep);
  EXPECT_DOUBLE_EQ(state.finished_cpu_s, 10);
  EXPECT_DOUBLE_EQ(state.running_done_cpu_s, 0);
  EXPECT_DOUBLE_EQ(state.left_cpu_s, 140);

  // Each job's weight alone, as the schedulers take it for what a resumed job restored.
  const std::vector<results::JobRecord> all = store.queue().jobs(sweep);
  EXPECT_DOUBLE_EQ(store.queue().job_work_cpu_s(all[0].job_id, sweep), 10);
  EXPECT_DOUBLE_EQ(store.queue().job_work_cpu_s(all[1].job_id, sweep), 90);
  EXPECT_DOUBLE_EQ(store.queue().job_work_cpu_s(all[2].job_id, sweep), 50);
  EXPECT_DOUBLE_EQ(store.queue().job_work_cpu_s(all[2].job_id, 0), 50) << "0: every sweep";
  EXPECT_DOUBLE_EQ(store.queue().job_work_cpu_s(12345, sweep), 0) << "no such job";
}

// A result's warnings (engine stats.warnings, e.g. a steady state not reached) travel
// with it into the table and the view, joined by "; ", beside its error bar's column; a
// result without any shows NULL there, never an empty text.
TEST(StoreResults, WarningsAreShownBesideTheNumbersInTheTableAndTheView) {
  Scratch scratch;
  Store store(scratch.file());
  const auto sweep = store.queue().create_sweep("warned", "{}", mass_jobs(2));
  JobOutput warned = output_with(10);
  warned.result_json =
      R"({"transmissibility_dB":10,"warnings":["steady state not reached","error bar wide"]})";
  warned.scalars.emplace_back("damping_effect_uncertainty_dB", 0.25);
  const auto first = store.queue().claim_job("w", 30, sweep);
  ASSERT_TRUE(first);
  ASSERT_TRUE(store.queue().finish_job(first->job_id, "w", warned));
  const auto second = store.queue().claim_job("w", 30, sweep);
  ASSERT_TRUE(second);
  ASSERT_TRUE(store.queue().finish_job(second->job_id, "w", output_with(11)));

  const JobResults::Table table = store.results().results_table(sweep);
  ASSERT_EQ(table.rows.size(), 2u);
  const std::size_t warned_row = cell(table, 0, "job_id") == Cell{first->job_id} ? 0 : 1;
  EXPECT_EQ(cell(table, warned_row, "warnings"),
            Cell{std::string("steady state not reached; error bar wide")});
  EXPECT_EQ(cell(table, warned_row, "damping_effect_uncertainty_dB"), real(0.25));
  EXPECT_EQ(cell(table, 1 - warned_row, "warnings"), kNull);
  RawDb raw(scratch.file());
  EXPECT_EQ(raw.value("SELECT warnings FROM results_view WHERE job_id = " +
                      std::to_string(first->job_id)),
            "steady state not reached; error bar wide");
  const SweepColumns columns = store.results().sweep_columns(sweep, {});
  ASSERT_EQ(columns.warnings.size(), 2u);
  EXPECT_EQ(columns.warnings[warned_row], "steady state not reached; error bar wide");
  EXPECT_FALSE(columns.warnings[1 - warned_row].has_value());
}

// Jobs without a prediction (queued before schema version 9, particle scenes) weigh the
// same, 1 s each: the time left is then counted in jobs, as before.
TEST(StoreState, UnpredictedJobsWeighOneEach) {
  Scratch scratch;
  Store store(scratch.file());
  const auto sweep = store.queue().create_sweep("plain", "{}", mass_jobs(4));
  const auto first = store.queue().claim_job("w", 30, sweep);
  ASSERT_TRUE(first);
  ASSERT_TRUE(store.queue().finish_job(first->job_id, "w", output_with(10)));
  const results::SweepState state = store.queue().sweep_state(sweep);
  EXPECT_DOUBLE_EQ(state.finished_cpu_s, 1);
  EXPECT_DOUBLE_EQ(state.left_cpu_s, 3);
}

TEST(StoreClaim, OldestQueuedJobOfTheAskedSweepComesFirst) {
  Scratch scratch;
  Store store(scratch.file());
  const auto first = store.queue().create_sweep("first", "{}", mass_jobs(2));
  const auto second = store.queue().create_sweep("second", "{}", mass_jobs(2, 2.0));
  const auto second_jobs = store.queue().jobs(second);

  const double before =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const auto from_second = store.queue().claim_job("w", 30, second);
  ASSERT_TRUE(from_second);
  EXPECT_EQ(from_second->job_id, second_jobs[0].job_id);
  EXPECT_EQ(from_second->status, JobStatus::running);
  EXPECT_EQ(from_second->worker, "w");
  EXPECT_EQ(from_second->attempts, 1);
  EXPECT_NEAR(from_second->started_unix_s, before, 5.0);
  EXPECT_NEAR(from_second->lease_expires_unix_s, from_second->started_unix_s + 30, 1e-3);

  const auto any1 = store.queue().claim_job("w", 30);
  const auto any2 = store.queue().claim_job("w", 30);
  ASSERT_TRUE(any1 && any2);
  EXPECT_EQ(any1->sweep_id, first);
  EXPECT_EQ(any1->index, 0);
  EXPECT_EQ(any2->sweep_id, first);
  EXPECT_EQ(any2->index, 1);
  EXPECT_EQ(store.queue().counts(0).running, 3);
  EXPECT_EQ(store.queue().counts(0).queued, 1);
}

TEST(StoreLease, ExpiredLeaseIsRequeuedAndReclaimedWithAttemptsKept) {
  Scratch scratch;
  Store a(scratch.file()), b(scratch.file());
  const auto sweep = a.queue().create_sweep("lease", "{}", mass_jobs(1));
  const auto other = a.queue().create_sweep("other", "{}", mass_jobs(1, 3.0));
  const auto claimed = a.queue().claim_job("a", 0.3, sweep);
  ASSERT_TRUE(claimed);
  EXPECT_FALSE(b.queue().claim_job("b", 60, sweep)) << "a live lease was taken";

  sleep_s(0.4);
  // A claim anywhere requeues it: worker cleared, attempts kept.
  ASSERT_TRUE(b.queue().claim_job("b", 60, other));
  const auto requeued = b.queue().job(claimed->job_id);
  EXPECT_EQ(requeued->status, JobStatus::queued);
  EXPECT_EQ(requeued->worker, "");
  EXPECT_EQ(requeued->attempts, 1);

  const auto reclaimed = b.queue().claim_job("b", 60, sweep);
  ASSERT_TRUE(reclaimed);
  EXPECT_EQ(reclaimed->job_id, claimed->job_id);
  EXPECT_EQ(reclaimed->worker, "b");
  EXPECT_EQ(reclaimed->attempts, 2);
}

TEST(StoreLease, RenewingKeepsTheJobAndRecordsProgress) {
  Scratch scratch;
  Store a(scratch.file()), b(scratch.file());
  const auto sweep = a.queue().create_sweep("renew", "{}", mass_jobs(1));
  const auto claimed = a.queue().claim_job("a", 0.3, sweep);
  ASSERT_TRUE(claimed);
  for (int i = 1; i <= 12; ++i) {  // 0.6 s, twice the lease
    sleep_s(0.05);
    EXPECT_TRUE(a.queue().renew_lease(claimed->job_id, "a", 0.3, 0.05 * i));
    EXPECT_FALSE(b.queue().claim_job("b", 60, sweep)) << "taken after " << 0.05 * i << " s";
  }
  EXPECT_NEAR(a.queue().job(claimed->job_id)->progress, 0.6, 1e-12);
  EXPECT_TRUE(a.queue().renew_lease(claimed->job_id, "a", 0.3, std::nan("")));
  EXPECT_NEAR(a.queue().job(claimed->job_id)->progress, 0.6, 1e-12) << "NaN progress is ignored";
  EXPECT_TRUE(a.queue().renew_lease(claimed->job_id, "a", 0.3, 7.0));
  EXPECT_EQ(a.queue().job(claimed->job_id)->progress, 1.0) << "progress is clamped to 0-1";
  sleep_s(0.4);
  EXPECT_TRUE(b.queue().claim_job("b", 60, sweep)) << "not requeued once renewals stopped";
}

TEST(StoreLease, StaleWorkerCannotOverwriteTheJobItLost) {
  Scratch scratch;
  Store a(scratch.file()), b(scratch.file());
  const auto sweep = a.queue().create_sweep("stale", "{}", mass_jobs(1));
  const auto job = a.queue().claim_job("a", 0.3, sweep);
  ASSERT_TRUE(job);
  sleep_s(0.4);
  ASSERT_TRUE(b.queue().claim_job("b", 60, sweep));

  EXPECT_FALSE(a.queue().finish_job(job->job_id, "a", output_with(1.0)));
  EXPECT_FALSE(a.queue().fail_job(job->job_id, "a", "too late"));
  EXPECT_FALSE(a.queue().renew_lease(job->job_id, "a", 60, 0.5));
  EXPECT_FALSE(a.queue().release_job(job->job_id, "a"));
  auto now = b.queue().job(job->job_id);
  EXPECT_EQ(now->status, JobStatus::running);
  EXPECT_EQ(now->worker, "b");
  EXPECT_EQ(now->error, "");
  EXPECT_EQ(now->progress, 0.0);
  EXPECT_FALSE(b.results().result_json(job->job_id));

  EXPECT_TRUE(b.queue().finish_job(job->job_id, "b", output_with(12.0)));
  EXPECT_EQ(b.results().result_json(job->job_id), output_with(12.0).result_json);
  EXPECT_FALSE(a.queue().finish_job(job->job_id, "a", output_with(1.0)))
      << "a finished job was rewritten";
  EXPECT_EQ(cell(b.results().results_table(sweep), 0, "transmissibility_dB"), real(12));
}

TEST(StoreLease, ReleasedJobIsQueuedAgainWithItsAttempts) {
  Scratch scratch;
  Store store(scratch.file());
  const auto sweep = store.queue().create_sweep("release", "{}", mass_jobs(1));
  const auto job = store.queue().claim_job("w", 60, sweep);
  ASSERT_TRUE(store.queue().release_job(job->job_id, "w"));
  const auto again = store.queue().claim_job("v", 60, sweep);
  ASSERT_TRUE(again);
  EXPECT_EQ(again->job_id, job->job_id);
  EXPECT_EQ(again->attempts, 2);
}

// ---------------------------------------------------------------------------------------
// Checkpoints: the latest of each unfinished job, written only by its lease holder

StoredCheckpoint checkpoint_of(const std::string& bytes, long step) {
  StoredCheckpoint c;
  c.blob = bytes;
  c.phase = "excite";
  c.step = step;
  return c;
}

TEST(StoreCheckpoints, OnlyTheLatestIsKeptAndOnlyTheLeaseHolderWrites) {
  Scratch scratch;
  Store a(scratch.file()), b(scratch.file());
  const auto sweep = a.queue().create_sweep("checkpoints", "{}", mass_jobs(1));
  const auto job = a.queue().claim_job("a", 0.3, sweep);
  ASSERT_TRUE(job);
  EXPECT_FALSE(a.checkpoints().find(job->job_id));
  const std::string first(1000, '\x01'), second("\x00\xff\x00 second", 10);
  ASSERT_TRUE(a.checkpoints().put(job->job_id, "a", checkpoint_of(first, 100)));
  ASSERT_TRUE(a.checkpoints().put(job->job_id, "a", checkpoint_of(second, 200)));
  EXPECT_EQ(RawDb(scratch.file()).value("SELECT count(*) FROM checkpoints"), "1");
  const auto kept = b.checkpoints().find(job->job_id);
  ASSERT_TRUE(kept);
  EXPECT_EQ(kept->blob, second) << "bytes kept exactly, NULs included";
  EXPECT_EQ(kept->step, 200);
  EXPECT_EQ(kept->worker, "a");
  // What a listing shows: the same row without its bytes.
  const auto described = b.checkpoints().describe(job->job_id);
  ASSERT_TRUE(described);
  EXPECT_TRUE(described->blob.empty());
  EXPECT_EQ(described->phase, "excite");
  EXPECT_EQ(described->step, 200);
  EXPECT_EQ(described->worker, "a");
  EXPECT_EQ(described->written_unix_s, kept->written_unix_s);
  EXPECT_GT(described->written_unix_s, 0);
  EXPECT_FALSE(a.checkpoints().put(job->job_id, "b", checkpoint_of(first, 300)))
      << "a worker without the lease wrote";

  // The lease expires and b takes the job over: the checkpoint stays for b to resume
  // from, and a, too late, can no longer replace it.
  sleep_s(0.4);
  ASSERT_TRUE(b.queue().claim_job("b", 60, sweep));
  EXPECT_EQ(b.checkpoints().find(job->job_id)->step, 200);
  EXPECT_FALSE(a.checkpoints().put(job->job_id, "a", checkpoint_of(first, 300)));
  EXPECT_EQ(b.checkpoints().find(job->job_id)->step, 200);
}

TEST(StoreCheckpoints, DeletedWhenTheResultIsStoredOrTheJobFails) {
  Scratch scratch;
  Store store(scratch.file());
  const auto sweep = store.queue().create_sweep("checkpoints", "{}", mass_jobs(2));
  const auto done = store.queue().claim_job("w", 60, sweep);
  const auto failed = store.queue().claim_job("w", 60, sweep);
  ASSERT_TRUE(done && failed);
  ASSERT_TRUE(store.checkpoints().put(done->job_id, "w", checkpoint_of("one", 1)));
  ASSERT_TRUE(store.checkpoints().put(failed->job_id, "w", checkpoint_of("two", 2)));
  ASSERT_TRUE(store.queue().finish_job(done->job_id, "w", output_with(1.0)));
  EXPECT_FALSE(store.checkpoints().find(done->job_id));
  EXPECT_TRUE(store.checkpoints().find(failed->job_id));
  ASSERT_TRUE(store.queue().fail_job(failed->job_id, "w", "diverged"));
  EXPECT_FALSE(store.checkpoints().find(failed->job_id));
  EXPECT_EQ(RawDb(scratch.file()).value("SELECT count(*) FROM checkpoints"), "0");
}

TEST(StoreCheckpoints, AJobReusedFromAnotherResultLosesItsCheckpoint) {
  Scratch scratch;
  Store store(scratch.file());
  // Two sweeps with the same job: the first sweep's copy ran part way, was put back in
  // the queue, and the second sweep's copy finished first.
  const auto first = store.queue().create_sweep("first", "{}", mass_jobs(1));
  const auto stalled = store.queue().claim_job("w", 60, first);
  ASSERT_TRUE(stalled);
  ASSERT_TRUE(store.checkpoints().put(stalled->job_id, "w", checkpoint_of("part", 1)));
  ASSERT_TRUE(store.queue().release_job(stalled->job_id, "w"));
  const auto second = store.queue().create_sweep("second", "{\"x\":1}", mass_jobs(1));
  const auto runner = store.queue().claim_job("v", 60, second);
  ASSERT_TRUE(runner);
  ASSERT_NE(runner->job_id, stalled->job_id);
  ASSERT_TRUE(store.queue().finish_job(runner->job_id, "v", output_with(1.0)));
  EXPECT_TRUE(store.queue().job(stalled->job_id)->reused);
  EXPECT_FALSE(store.checkpoints().find(stalled->job_id));
}

// ---------------------------------------------------------------------------------------
// Sweeps: reuse, resume, cancel, failure

TEST(StoreReuse, SucceededIdentityIsReusedByALaterSweepWithoutRunning) {
  Scratch scratch;
  Store store(scratch.file());
  const auto jobs = mass_jobs(2);
  const auto first = store.queue().create_sweep("first", "{\"n\":1}", jobs);
  const auto ran = store.queue().claim_job("w", 60, first);  // jobs[0]
  ASSERT_TRUE(store.queue().finish_job(ran->job_id, "w", output_with(11.5, 30)));

  // jobs[0] again beside a new point; jobs[1] never ran, so it is not reusable.
  const auto fresh = job_for(scene_json(9.0, 1.0));
  const auto second = store.queue().create_sweep("second", "{\"n\":2}", {jobs[0], jobs[1], fresh});
  const auto second_jobs = store.queue().jobs(second);
  ASSERT_EQ(second_jobs.size(), 3u);
  EXPECT_EQ(second_jobs[0].status, JobStatus::succeeded);
  EXPECT_TRUE(second_jobs[0].reused);
  EXPECT_EQ(second_jobs[0].reused_from, ran->job_id);
  EXPECT_EQ(second_jobs[0].attempts, 0);
  EXPECT_EQ(second_jobs[1].status, JobStatus::queued);
  EXPECT_FALSE(second_jobs[1].reused);
  EXPECT_EQ(store.queue().counts(second).succeeded, 1);
  EXPECT_EQ(store.queue().counts(second).queued, 2);
  EXPECT_EQ(store.results().result_json(second_jobs[0].job_id), output_with(11.5).result_json);
  EXPECT_EQ(bits_of(store.results().series(second_jobs[0].job_id)), bits_of(sample_series(30)));

  const auto table = store.results().results_table(second);
  EXPECT_EQ(cell(table, 0, "reused"), integer(1));
  EXPECT_EQ(cell(table, 0, "status"), words("succeeded"));
  EXPECT_EQ(cell(table, 0, "transmissibility_dB"), real(11.5));
  EXPECT_EQ(cell(table, 0, "damping_effect_dB"), real(19.8 - 11.5));
  EXPECT_EQ(cell(table, 1, "reused"), integer(0));

  // The reused job is claimed by nobody; a third sweep reuses the job that ran, never a
  // reused one.
  std::set<std::int64_t> claimed;
  while (auto job = store.queue().claim_job("w", 60, second)) claimed.insert(job->job_id);
  EXPECT_EQ(claimed, (std::set{second_jobs[1].job_id, second_jobs[2].job_id}));
  const auto third = store.queue().create_sweep("third", "{\"n\":3}", {jobs[0]});
  EXPECT_EQ(store.queue().jobs(third)[0].reused_from, ran->job_id);
}

TEST(StoreReuse, QueuedTwinBecomesReusedWhenTheFirstFinishes) {
  Scratch scratch;
  Store store(scratch.file());
  const auto jobs = mass_jobs(1);
  const auto a = store.queue().create_sweep("a", "{}", jobs);
  const auto b = store.queue().create_sweep("b", "{}", jobs);  // created before a's job ran
  EXPECT_EQ(store.queue().jobs(b)[0].status, JobStatus::queued);
  const auto job = store.queue().claim_job("w", 60, a);
  ASSERT_TRUE(store.queue().finish_job(job->job_id, "w", output_with(9.0)));
  const auto twin = store.queue().jobs(b)[0];
  EXPECT_EQ(twin.status, JobStatus::succeeded);
  EXPECT_EQ(twin.reused_from, job->job_id);
  EXPECT_FALSE(store.queue().claim_job("w", 60));
}

TEST(StoreReuse, FailedJobIsKeptWithItsErrorAndNotReused) {
  Scratch scratch;
  Store store(scratch.file());
  const auto jobs = mass_jobs(2);
  const auto sweep = store.queue().create_sweep("fails", "{}", jobs);
  const auto job = store.queue().claim_job("w", 60, sweep);
  ASSERT_TRUE(
      store.queue().fail_job(job->job_id, "w", "/numerics/time_step_s: unstable at t = 0.01 s"));
  const auto failed = store.queue().job(job->job_id);
  EXPECT_EQ(failed->status, JobStatus::failed);
  EXPECT_EQ(failed->error, "/numerics/time_step_s: unstable at t = 0.01 s");
  EXPECT_GT(failed->finished_unix_s, 0);
  EXPECT_TRUE(store.queue().claim_job("w", 60, sweep)) << "a failure stopped the sweep";
  const auto again = store.queue().create_sweep("again", "{}", {jobs[0]});
  EXPECT_EQ(store.queue().jobs(again)[0].status, JobStatus::queued);
}

TEST(StoreSweep, SameNameAndDescriptionResumesTheSweep) {
  Scratch scratch;
  Store store(scratch.file());
  const auto sweep = store.queue().create_sweep("demo", "{\"axes\":[1]}", mass_jobs(3));
  const auto job = store.queue().claim_job("w", 60, sweep);
  ASSERT_TRUE(store.queue().finish_job(job->job_id, "w", output_with(10)));

  EXPECT_EQ(store.queue().create_sweep("demo", "{\"axes\":[1]}", mass_jobs(3)), sweep);
  const auto jobs = store.queue().jobs(sweep);
  ASSERT_EQ(jobs.size(), 3u) << "jobs were added twice";
  EXPECT_EQ(jobs[0].status, JobStatus::succeeded);
  EXPECT_EQ(store.queue().counts(sweep).queued, 2);
  EXPECT_EQ(store.queue().counts(0).total(), 3);

  const auto edited = store.queue().create_sweep("demo", "{\"axes\":[2]}", mass_jobs(3));
  const auto renamed = store.queue().create_sweep("demo2", "{\"axes\":[1]}", mass_jobs(3));
  EXPECT_NE(edited, sweep);
  EXPECT_NE(renamed, sweep);
  EXPECT_NE(renamed, edited);
}

TEST(StoreSweep, ARefusedJobLeavesNoTrace) {
  Scratch scratch;
  Store store(scratch.file());
  auto jobs = mass_jobs(3);
  jobs[2].scene_json = "{not json";
  try {
    store.queue().create_sweep("broken", "{}", jobs);
    FAIL() << "a job with invalid scene JSON was queued";
  } catch (const StoreError& error) {
    EXPECT_NE(std::string(error.what()).find("scene_json_is_json"), std::string::npos)
        << error.what();
  }
  EXPECT_EQ(store.queue().counts(0).total(), 0);
  EXPECT_EQ(RawDb(scratch.file()).value("SELECT count(*) FROM sweeps"), "0");
}

TEST(StoreCancel, CancelStopsQueuedAndRunningJobsOfThatSweepOnly) {
  Scratch scratch;
  Store store(scratch.file());
  const auto sweep = store.queue().create_sweep("cancel", "{}", mass_jobs(3));
  const auto other = store.queue().create_sweep("other", "{}", mass_jobs(1, 2.0));
  const auto done = store.queue().claim_job("w", 60, sweep);
  ASSERT_TRUE(store.queue().finish_job(done->job_id, "w", output_with(10)));
  const auto running = store.queue().claim_job("w", 60, sweep);
  EXPECT_FALSE(store.queue().sweep_cancelled(sweep));

  store.queue().cancel_sweep(sweep);
  EXPECT_TRUE(store.queue().sweep_cancelled(sweep));
  EXPECT_FALSE(store.queue().sweep_cancelled(other));
  const SweepCounts counts = store.queue().counts(sweep);
  EXPECT_EQ(counts.succeeded, 1);
  EXPECT_EQ(counts.cancelled, 2);
  EXPECT_EQ(counts.running + counts.queued, 0);
  EXPECT_FALSE(store.queue().renew_lease(running->job_id, "w", 60, 0.5))
      << "the worker was not told";
  EXPECT_FALSE(store.queue().finish_job(running->job_id, "w", output_with(10)));
  EXPECT_EQ(store.queue().job(running->job_id)->status, JobStatus::cancelled);

  const auto next = store.queue().claim_job("w", 60);
  ASSERT_TRUE(next);
  EXPECT_EQ(next->sweep_id, other);
  EXPECT_FALSE(store.queue().claim_job("w", 60));
  EXPECT_THROW(store.queue().cancel_sweep(999), StoreError);
}

// ---------------------------------------------------------------------------------------
// Series

TEST(StoreSeries, CodecRoundTripIsBitExactForEveryDouble) {
  std::vector<double> values = {0.0,
                                -0.0,
                                1.0,
                                -1.0,
                                std::numeric_limits<double>::infinity(),
                                -std::numeric_limits<double>::infinity(),
                                std::numeric_limits<double>::denorm_min(),
                                std::numeric_limits<double>::max(),
                                std::numeric_limits<double>::lowest(),
                                std::bit_cast<double>(std::uint64_t{0x7ff8dead0000beefu}),  // NaN
                                std::bit_cast<double>(std::uint64_t{0xfff0000000000001u}),  // sNaN
                                1e-300};
  std::mt19937_64 random(42);
  for (int i = 0; i < 6 * 500; ++i) values.push_back(std::bit_cast<double>(random()));
  while (values.size() % 6) values.push_back(0.5);
  const std::string blob = encode_series(values, 6);
  EXPECT_EQ(bits_of(decode_series(blob)), bits_of(values));
  // Random bits do not pack: each column falls back to raw, 9 bytes over 8 a value.
  EXPECT_LE(blob.size(), 16 + 6 * 9 + 8 * values.size());

  const auto smooth = sample_series(2000);
  const std::string packed = encode_series(smooth, 6);
  EXPECT_EQ(bits_of(decode_series(packed)), bits_of(smooth));
  EXPECT_LT(packed.size(), 8 * smooth.size()) << "smooth signals did not pack";
  // A column that stays zero (a ceiling the granules never touch) costs one bit a sample:
  // the header, then per column a method byte, a size and 2000 bits.
  EXPECT_EQ(encode_series(std::vector<double>(6 * 2000, 0.0), 6).size(),
            16 + 6 * (1 + 8 + 2000 / 8));

  EXPECT_TRUE(decode_series(encode_series({}, 6)).empty());
}

TEST(StoreSeries, DamagedBlobIsAnErrorNotNumbers) {
  const std::string blob = encode_series(sample_series(10), 6);
  EXPECT_THROW(decode_series(blob.substr(0, blob.size() - 1)), StoreError);
  EXPECT_THROW(decode_series(blob + '\0'), StoreError);
  EXPECT_THROW(decode_series("GDS\x02" + blob.substr(4)), StoreError);
  EXPECT_THROW(decode_series(""), StoreError);
  std::string huge = blob;
  huge[8] = '\x7f';  // a row count far beyond the bytes
  EXPECT_THROW(decode_series(huge), StoreError);
  EXPECT_THROW(encode_series(std::vector<double>(7), 6), StoreError);
}

TEST(StoreSeries, FinishedJobSeriesComesBackBitExact) {
  Scratch scratch;
  Store store(scratch.file());
  const auto sweep = store.queue().create_sweep("series", "{}", mass_jobs(1));
  const auto job = store.queue().claim_job("w", 60, sweep);
  JobOutput output = output_with(10, 1500);
  output.series[7] = -0.0;
  output.series[8] = std::numeric_limits<double>::denorm_min();

  JobOutput ragged = output;
  ragged.series.pop_back();
  EXPECT_THROW(store.queue().finish_job(job->job_id, "w", ragged), StoreError);
  EXPECT_EQ(store.queue().job(job->job_id)->status, JobStatus::running) << "a refused finish wrote";

  ASSERT_TRUE(store.queue().finish_job(job->job_id, "w", output));
  EXPECT_EQ(bits_of(store.results().series(job->job_id)), bits_of(output.series));
  EXPECT_TRUE(store.results().series(job->job_id + 100).empty());
}

// ---------------------------------------------------------------------------------------
// The results table and view

TEST(StoreTable, ResultsTableHasTheViewColumnsThenTheOtherSweptPaths) {
  Scratch scratch;
  Store store(scratch.file());
  // One scene gives a fill ratio and a displacement amplitude instead of mass and
  // acceleration. The table shows what the sweeper recorded in job_parameters (the swept
  // paths, then each field of the list the scene has, and the derived excitation level:
  // sweeper/sweeps/sweep.cpp, results/fields.hpp add_derived), so each job here records that by
  // hand; mass and count fall back to the engine's realised values.
  const std::string by_fill =
      R"({"excitation":{"amplitude_m":4.69e-7,"frequency_Hz":230.0},"granules":{"diameter_m":)"
      R"(0.006,"fill_ratio":0.5,"friction_granule":0.3,"friction_wall":0.25},"kind":"damper",)"
      R"("link":{"length_m":0.3},"numerics":{"seed":7}})";
  const double omega = 2 * std::numbers::pi * 230.0;
  const auto scene_fields = [](std::vector<std::pair<std::string, double>> swept, int seed) {
    for (const auto& field :
         std::vector<std::pair<std::string, double>>{{"excitation.frequency_Hz", 230.0},
                                                     {"link.length_m", 0.3},
                                                     {"granules.friction_wall", 0.25},
                                                     {"granules.friction_granule", 0.3},
                                                     {"granules.diameter_m", 0.006},
                                                     {"numerics.seed", seed}})
      swept.push_back(field);
    return swept;
  };
  const std::vector<NewJob> jobs = {
      job_for(scene_json(0.75, 1.0),
              scene_fields({{"granules.mass_kg", 0.75},
                            {"granules.restitution", 0.04},
                            {"link.damping_Ns_per_m", 2676.485},
                            {"excitation.acceleration_m_s2", 1.0},
                            {"excitation.amplitude_m", 1.0 / (omega * omega)}},
                           1)),
      job_for(scene_json(1.45, 1.0),
              scene_fields({{"granules.mass_kg", 1.45},
                            {"granules.restitution", 0.1},
                            {"link.damping_Ns_per_m", 4800},
                            {"excitation.acceleration_m_s2", 1.0},
                            {"excitation.amplitude_m", 1.0 / (omega * omega)}},
                           1)),
      job_for(by_fill, scene_fields({{"granules.restitution", 0.2},
                                     {"granules.fill_ratio", 0.5},
                                     {"excitation.amplitude_m", 4.69e-7},
                                     {"excitation.acceleration_m_s2", 4.69e-7 * omega * omega}},
                                    7)),
  };
  const auto sweep = store.queue().create_sweep("table", "{}", jobs);
  const auto other = store.queue().create_sweep("other", "{}", mass_jobs(1, 5.0));
  const auto ids = store.queue().jobs(sweep);
  const auto j0 = store.queue().claim_job("w", 60, sweep);
  ASSERT_TRUE(store.queue().finish_job(j0->job_id, "w", output_with(12.5)));
  const auto j1 = store.queue().claim_job("w", 60, sweep);
  const auto j2 = store.queue().claim_job("w", 60, sweep);
  ASSERT_TRUE(store.queue().finish_job(j2->job_id, "w", output_with(14.5)));
  ASSERT_TRUE(store.queue().release_job(j1->job_id, "w"));  // left queued: no figures yet

  const JobResults::Table table = store.results().results_table(sweep);
  const std::vector<std::string> expected_columns = {"job_id",
                                                     "sweep_id",
                                                     "status",
                                                     "reused",
                                                     "granules_mass_kg",
                                                     "granules_fill_ratio",
                                                     "granules_count",
                                                     "excitation_acceleration_m_s2",
                                                     "excitation_amplitude_m",
                                                     "excitation_frequency_Hz",
                                                     "link_length_m",
                                                     "granules_friction_wall",
                                                     "granules_friction_granule",
                                                     "granules_diameter_m",
                                                     "numerics_seed",
                                                     "transmissibility_dB",
                                                     "transmissibility_uncertainty_dB",
                                                     "bare_transmissibility_dB",
                                                     "damping_effect_dB",
                                                     "damping_effect_uncertainty_dB",
                                                     "rigid_mass_transmissibility_dB",
                                                     "rigid_mass_damping_effect_dB",
                                                     "dissipative_damping_effect_dB",
                                                     "steps",
                                                     "wall_time_s",
                                                     "warnings",
                                                     "granules_restitution",
                                                     "link_damping_Ns_per_m"};
  EXPECT_EQ(table.columns, expected_columns);
  ASSERT_EQ(table.rows.size(), 3u);

  const std::map<std::string, Cell> first = {{"job_id", integer(ids[0].job_id)},
                                             {"sweep_id", integer(sweep)},
                                             {"status", words("succeeded")},
                                             {"reused", integer(0)},
                                             {"granules_mass_kg", real(0.75)},
                                             {"granules_fill_ratio", kNull},
                                             {"granules_count", integer(78)},
                                             {"excitation_acceleration_m_s2", real(1)},
                                             {"excitation_frequency_Hz", real(230)},
                                             {"link_length_m", real(0.3)},
                                             {"granules_friction_wall", real(0.25)},
                                             {"granules_friction_granule", real(0.3)},
                                             {"granules_diameter_m", real(0.006)},
                                             {"numerics_seed", integer(1)},
                                             {"transmissibility_dB", real(12.5)},
                                             {"bare_transmissibility_dB", real(19.8)},
                                             {"damping_effect_dB", real(19.8 - 12.5)},
                                             {"rigid_mass_transmissibility_dB", real(17.9)},
                                             {"rigid_mass_damping_effect_dB", real(19.8 - 17.9)},
                                             {"dissipative_damping_effect_dB", real(17.9 - 12.5)},
                                             {"steps", integer(168780)},
                                             {"wall_time_s", real(2.5)},
                                             {"granules_restitution", real(0.04)},
                                             {"link_damping_Ns_per_m", real(2676.485)}};
  for (const auto& [name, value] : first) EXPECT_EQ(cell(table, 0, name), value) << name;
  // a = A / (2 pi f)^2 (docs/scenes.md), to rounding.
  EXPECT_NEAR(std::get<double>(cell(table, 0, "excitation_amplitude_m")), 1.0 / (omega * omega),
              1e-15 / (omega * omega));

  EXPECT_EQ(cell(table, 1, "status"), words("queued"));
  EXPECT_EQ(cell(table, 1, "granules_mass_kg"), real(1.45));
  for (const char* figure :
       {"granules_count", "transmissibility_dB", "damping_effect_dB", "steps", "wall_time_s"}) {
    EXPECT_EQ(cell(table, 1, figure), kNull) << figure;
  }
  EXPECT_EQ(cell(table, 1, "link_damping_Ns_per_m"), real(4800));

  EXPECT_EQ(cell(table, 2, "granules_fill_ratio"), real(0.5));
  EXPECT_EQ(cell(table, 2, "granules_mass_kg"), real(0.1005)) << "the engine's realised mass";
  EXPECT_EQ(cell(table, 2, "excitation_amplitude_m"), real(4.69e-7));
  EXPECT_NEAR(std::get<double>(cell(table, 2, "excitation_acceleration_m_s2")),
              4.69e-7 * omega * omega, 1e-15 * 4.69e-7 * omega * omega);
  EXPECT_EQ(cell(table, 2, "numerics_seed"), integer(7));
  EXPECT_EQ(cell(table, 2, "transmissibility_dB"), real(14.5));
  EXPECT_EQ(cell(table, 2, "link_damping_Ns_per_m"), kNull);

  // Every sweep: the other sweep's row too; its sweep alone: only the view's columns.
  EXPECT_EQ(store.results().results_table(0).rows.size(), 4u);
  EXPECT_EQ(store.results().results_table(other).columns.size(), expected_columns.size() - 2);

  // The plain sqlite3 shell sees the same view.
  RawDb raw(scratch.file());
  const auto rows =
      raw.rows("SELECT job_id, damping_effect_dB FROM results_view WHERE granules_mass_kg = 0.75");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0][0], std::to_string(ids[0].job_id));
  EXPECT_NEAR(std::stod(rows[0][1]), 19.8 - 12.5, 1e-12);
}

TEST(StoreTable, AFailedJobsStoredErrorIsTheLastColumn) {
  Scratch scratch;
  Store store(scratch.file());
  const auto sweep = store.queue().create_sweep("errors", "{}", mass_jobs(3));
  const std::vector<std::string> before = store.results().results_table(sweep).columns;
  EXPECT_EQ(std::count(before.begin(), before.end(), "error"), 0) << "no failed job, no column";
  const auto first = store.queue().claim_job("w", 60, sweep);
  ASSERT_TRUE(store.queue().finish_job(first->job_id, "w", output_with(12.5)));
  const auto second = store.queue().claim_job("w", 60, sweep);
  const std::string error = "/numerics/duration_s: too short, \"quoted\"";
  ASSERT_TRUE(store.queue().fail_job(second->job_id, "w", error));

  const JobResults::Table table = store.results().results_table(sweep);
  ASSERT_EQ(table.columns.back(), "error");
  ASSERT_EQ(table.rows.size(), 3u);
  EXPECT_EQ(table.rows[0].back(), kNull) << "succeeded";
  EXPECT_EQ(table.rows[1].back(), words(error));
  EXPECT_EQ(table.rows[2].back(), kNull) << "queued";
  const auto other = store.queue().create_sweep("other", "{}", mass_jobs(1, 5.0));
  EXPECT_EQ(store.results().results_table(other).columns.back(), "warnings")
      << "another sweep's failure is not this sweep's column (the view's last column is last)";
}

TEST(StoreSettledBed, FirstBedPutUnderAKeyIsKept) {
  Scratch scratch;
  Store store(scratch.file());
  const std::string bed("\0positions\xff", 11);
  store.settled_beds().put("key", bed);
  store.settled_beds().put("key", "another");
  EXPECT_EQ(store.settled_beds().find("key"), bed);
  EXPECT_EQ(store.settled_beds().find("missing"), std::nullopt);
}

TEST(StoreDigest, Sha256MatchesFips180AndPythonHashlib) {
  // FIPS 180-4 examples (the "abc" and 448-bit messages, a million a's), then lengths
  // around the padding boundaries, checked against Python's hashlib.
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  const std::map<std::size_t, std::string> boundaries = {
      {55, "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318"},
      {56, "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a"},
      {63, "7d3e74a05d7db15bce4ad9ec0658ea98e3f06eeecf16b4c6fff2da457ddc2f34"},
      {64, "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb"},
      {119, "31eba51c313a5c08226adf18d4a359cfdfd8d2e816b13f4af952f7ea6584dcfb"},
      {120, "2f3d335432c70b580af0e8e1b3674a7c020d683aa5f73aaaedfdc55af904c21c"}};
  for (const auto& [length, digest] : boundaries) {
    EXPECT_EQ(sha256_hex(std::string(length, 'a')), digest) << length << " bytes";
  }
}

// ---------------------------------------------------------------------------------------
// kill -9

// A real process claims and finishes jobs, telling the parent after each claim and each
// finish_job that returned, and is killed with SIGKILL just after a claim, while it
// encodes and writes that job's result. Every reported finish must be succeeded with its
// whole series, no succeeded job may lack its result, and once the dead worker's lease
// has run out a new worker runs exactly the jobs that were not finished.
TEST(StoreCrash, KillNineLosesNoFinishedJobAndForgetsNone) {
  Scratch scratch;
  constexpr int kJobs = 200;
  std::int64_t sweep = 0;
  {
    Store store(scratch.file());
    sweep = store.queue().create_sweep("crash", "{}", mass_jobs(kJobs));
  }
  const JobOutput output = output_with(10, 20000);  // ~1 MB of series: a long finish_job
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {  // the worker: +id claimed, -id finished
    ::close(pipe_fds[0]);
    auto tell = [&](std::int64_t message) {
      if (::write(pipe_fds[1], &message, sizeof message) != sizeof message) ::_exit(5);
    };
    try {
      Store store(scratch.file());
      while (auto job = store.queue().claim_job("doomed", 0.5, sweep)) {
        tell(job->job_id);
        if (!store.queue().finish_job(job->job_id, "doomed", output)) ::_exit(4);
        tell(-job->job_id);
      }
    } catch (...) {
      ::_exit(3);
    }
    ::_exit(0);
  }
  ::close(pipe_fds[1]);
  // The parent times each claim-to-finish and kills at a random instant within the next
  // one, so that the kill lands inside finish_job (encoding, or mid-transaction) even on a
  // loaded machine.
  using Clock = std::chrono::steady_clock;
  std::set<std::int64_t> reported;
  int claims = 0;
  Clock::time_point claimed_at;
  Clock::duration finish_time{};
  auto read_one = [&] {
    std::int64_t message = 0;
    if (::read(pipe_fds[0], &message, sizeof message) != sizeof message) return false;
    if (message > 0) {
      ++claims;
      claimed_at = Clock::now();
    } else {
      reported.insert(-message);
      finish_time = Clock::now() - claimed_at;
    }
    return true;
  };
  while (claims < 6 && read_one()) {
  }
  std::uniform_real_distribution<double> fraction(0.0, 0.6);
  std::mt19937 random(std::random_device{}());
  std::this_thread::sleep_for(finish_time * fraction(random));
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  while (read_one()) {
  }
  ::close(pipe_fds[0]);
  ASSERT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL)
      << "the worker was not killed mid-sweep (exit " << WEXITSTATUS(status) << ")";
  ASSERT_GE(reported.size(), 5u);
  ASSERT_LT(reported.size(), static_cast<std::size_t>(kJobs));

  Store store(scratch.file());
  EXPECT_EQ(RawDb(scratch.file()).value("PRAGMA integrity_check"), "ok");
  std::set<std::int64_t> finished;
  int running = 0;
  for (const auto& job : store.queue().jobs(sweep)) {
    if (job.status == JobStatus::succeeded) {
      finished.insert(job.job_id);
      ASSERT_TRUE(store.results().result_json(job.job_id))
          << "job " << job.job_id << " has no result";
      EXPECT_EQ(store.results().series(job.job_id).size(), output.series.size());
    } else if (job.status == JobStatus::running) {
      ++running;
    } else {
      EXPECT_EQ(job.status, JobStatus::queued) << "job " << job.job_id;
    }
  }
  for (std::int64_t id : reported) EXPECT_TRUE(finished.count(id)) << "lost job " << id;
  EXPECT_EQ(bits_of(store.results().series(*reported.begin())), bits_of(output.series));
  EXPECT_LE(running, 1);

  sleep_s(0.6);  // the dead worker's lease runs out
  std::set<std::int64_t> rerun;
  while (auto job = store.queue().claim_job("survivor", 60, sweep)) {
    EXPECT_FALSE(finished.count(job->job_id)) << "job " << job->job_id << " ran twice";
    rerun.insert(job->job_id);
    ASSERT_TRUE(store.queue().finish_job(job->job_id, "survivor", output_with(10)));
  }
  EXPECT_EQ(finished.size() + rerun.size(), static_cast<std::size_t>(kJobs));
  EXPECT_EQ(store.queue().counts(sweep).succeeded, kJobs);
}

}  // namespace
}  // namespace granudamp::results
