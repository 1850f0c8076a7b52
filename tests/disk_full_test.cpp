// A full disk under the store (docs/reliability.md "Faults"): a command that must write
// says so and exits with the store code (3), what was stored before is unchanged, and the
// same command succeeds once there is room; `serve` answers 507 to what it cannot store,
// goes on serving reads, and takes the same request once there is room; a job whose
// result cannot be stored when it ends runs again once there is room; `run --out` on a
// full disk prints its result, says which file it could not write and why, and leaves a
// previous run's files whole. The disk is a
// real tmpfs (64 MiB) filled by a real file; the tests need root (CI runs as root) and are
// skipped, saying why, where mounting is not allowed.
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/mount.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "serve_process.hpp"
#include "tmpfs_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using granudamp::testing::answer_of;
using granudamp::testing::read_text;
using nlohmann::json;
using namespace std::chrono_literals;

// The bare link (no granules): closed form, no DEM, so a job takes milliseconds.
json bare_scene(double frequency_Hz) {
  return {{"kind", "damper"},
          {"excitation", {{"acceleration_m_s2", 1.0}, {"frequency_Hz", frequency_Hz}}},
          {"granules", {{"count", 0}, {"restitution", 0.04}}}};
}

// Four 6 mm granules shaken for 3 s (a few seconds of DEM, long enough to fill the disk
// while it runs; 0.04 s was once enough, before the engine stopped opening an OpenMP
// region per loop), sampled every 375 us: a result with a series of 8,000 samples (about
// 400 kB), more than the WAL file keeps from the requests before it.
json dem_scene() {
  return {{"kind", "damper"},
          {"excitation", {{"acceleration_m_s2", 1.0}, {"frequency_Hz", 230}}},
          {"granules", {{"count", 4}, {"diameter_m", 0.006}, {"restitution", 0.04}}},
          {"numerics", {{"duration_s", 3.0}, {"settle_max_s", 0.005}, {"steady_state_cycles", 2}}},
          {"output", {{"sample_interval_s", 3.75e-4}}}};
}

json bare_sweep(const std::string& name, int jobs) {
  std::vector<double> frequencies;
  for (int i = 0; i < jobs; ++i) frequencies.push_back(100 + i);
  return {{"name", name},
          {"scene", bare_scene(230)},
          {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", frequencies}}}}};
}

// Every row of the store's tables but the sweep `except_name`'s, as text, read with
// SQLite alone: what "nothing stored changed" compares.
std::string stored_rows(const std::string& file) {
  sqlite3* db = nullptr;
  sqlite3_open_v2(file.c_str(), &db, SQLITE_OPEN_READONLY, nullptr);
  std::string rows;
  for (const char* sql :
       {"SELECT id, name, description_hash, cancelled FROM sweeps ORDER BY id",
        "SELECT id, sweep_id, identity, status, reused_from FROM jobs ORDER BY id",
        "SELECT job_id, result_json, result_sha256 FROM results ORDER BY job_id",
        "SELECT job_id, blob_sha256 FROM series ORDER BY job_id", "PRAGMA integrity_check"}) {
    sqlite3_stmt* statement = nullptr;
    if (sqlite3_prepare_v2(db, sql, -1, &statement, nullptr) != SQLITE_OK) {
      rows += std::string("error: ") + sqlite3_errmsg(db) + "\n";
      continue;
    }
    while (sqlite3_step(statement) == SQLITE_ROW) {
      for (int c = 0; c < sqlite3_column_count(statement); ++c) {
        const auto* text = sqlite3_column_text(statement, c);
        rows += text ? reinterpret_cast<const char*>(text) : "NULL";
        rows += '|';
      }
      rows += '\n';
    }
    sqlite3_finalize(statement);
  }
  sqlite3_close(db);
  return rows;
}

class FullDisk : public granudamp::testing::TmpfsTest {
 protected:
  FullDisk() : TmpfsTest("granudamp_fulldisk_", "size=64m") {}
  // Writes a file on the disk until the disk refuses (ENOSPC).
  void fill_disk() {
    std::FILE* filler = std::fopen((disk_ / "filler").c_str(), "wb");
    ASSERT_NE(filler, nullptr);
    const std::vector<char> block(64 << 10, 'x');
    while (std::fwrite(block.data(), 1, block.size(), filler) == block.size()) {
    }
    std::fclose(filler);
    std::FILE* more = std::fopen((disk_ / "filler").c_str(), "ab");
    ASSERT_NE(more, nullptr);
    std::fputc('x', more);
    EXPECT_NE(std::fflush(more), 0) << "the disk is full";
    std::fclose(more);
  }
  void make_room() { fs::remove(disk_ / "filler"); }
  fs::path write_sweep(const json& sweep) {
    const fs::path file = dir_ / (sweep["name"].get<std::string>() + ".json");
    std::ofstream(file) << sweep.dump();
    return file;
  }
};

TEST_F(FullDisk, ASweepThatCannotBeStoredExitsWithTheStoreCodeAndChangesNothing) {
  ASSERT_EQ(run({"sweep", write_sweep(bare_sweep("before", 3)).string(), "--db", db_}), 0)
      << output();
  const std::string before = stored_rows(db_);
  ASSERT_NE(before.find("before"), std::string::npos) << before;
  fill_disk();
  // 200 jobs: more than the room the WAL file kept from the first sweep.
  const fs::path full = write_sweep(bare_sweep("full", 200));
  EXPECT_EQ(run({"sweep", full.string(), "--db", db_}), 3) << output();
  EXPECT_NE(output().find("full"), std::string::npos) << output();
  EXPECT_NE(output().find("store.sqlite"), std::string::npos) << output();
  make_room();
  EXPECT_EQ(stored_rows(db_), before) << "what was stored is unchanged";
  // With room again the same command runs it.
  EXPECT_EQ(run({"sweep", full.string(), "--db", db_}), 0) << output();
  EXPECT_NE(stored_rows(db_).find("full"), std::string::npos);
}

TEST_F(FullDisk, ServeAnswers507GoesOnServingReadsAndRecoversWhenThereIsRoom) {
  granudamp::testing::Server server(dir_, db_);
  ASSERT_GT(server.port(), 0) << server.errors();
  const auto http = server.client();
  const auto first =
      answer_of(http->Post("/v1/sweeps", bare_sweep("before", 3).dump(), "application/json"));
  ASSERT_EQ(first.status, 201) << first.body;
  for (int i = 0; i < 200; ++i) {  // its jobs are done in milliseconds
    if (answer_of(http->Get("/v1/sweeps/1")).doc()["counts"]["succeeded"] == 3) break;
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_EQ(answer_of(http->Get("/v1/sweeps/1")).doc()["counts"]["succeeded"], 3);
  const std::string before = stored_rows(db_);

  fill_disk();
  const std::string big = bare_sweep("full", 1000).dump();
  const auto refused = answer_of(http->Post("/v1/sweeps", big, "application/json"));
  EXPECT_EQ(refused.status, 507) << refused.body;
  EXPECT_NE(refused.body.find("urn:granudamp:problem:insufficient-storage"), std::string::npos)
      << refused.body;
  EXPECT_EQ(answer_of(http->Get("/v1/health")).status, 200) << "reads go on";
  EXPECT_EQ(answer_of(http->Get("/v1/sweeps/1")).status, 200) << "reads go on";
  EXPECT_EQ(answer_of(http->Get("/v1/jobs/1")).status, 200) << "reads go on";
  EXPECT_EQ(stored_rows(db_), before) << "what was stored is unchanged";

  make_room();
  const auto run = answer_of(http->Post("/v1/runs", bare_scene(333).dump(), "application/json"));
  ASSERT_EQ(run.status, 201) << run.body;
  std::string status;
  for (int i = 0; i < 600 && status != "succeeded"; ++i) {
    status = answer_of(http->Get(run.location)).doc().value("status", "");
    if (status != "succeeded") std::this_thread::sleep_for(100ms);
  }
  EXPECT_EQ(status, "succeeded") << "the worker pool runs again";
  const auto taken = answer_of(http->Post("/v1/sweeps", big, "application/json"));
  EXPECT_EQ(taken.status, 201) << "the request refused before is taken" << taken.body;
  server.process().signal(SIGTERM);
  EXPECT_EQ(server.process().wait(20s), 0) << server.errors();
}

TEST_F(FullDisk, ARunThatCannotWriteItsFilesPrintsItsResultAndLeavesThePreviousFilesWhole) {
  const fs::path out = disk_ / "out";
  const fs::path scene = dir_ / "bare.json";
  std::ofstream(scene) << bare_scene(230).dump();
  ASSERT_EQ(run({"run", scene.string(), "--out", out.string()}), 0) << output();
  const std::string previous = read_text(out / "result.json");
  ASSERT_NE(previous.find("transmissibility_dB"), std::string::npos) << previous;

  fill_disk();
  EXPECT_EQ(
      run({"run", scene.string(), "--set", "excitation.frequency_Hz=240", "--out", out.string()}),
      1)
      << output();
  EXPECT_NE(
      output().find("cannot write " + (out / "result.json").string() + ": No space left on device"),
      std::string::npos)
      << output();
  EXPECT_NE(last_.out.find("transmissibility_dB"), std::string::npos)
      << "the result is printed though its files could not be written";
  EXPECT_EQ(read_text(out / "result.json"), previous) << "the previous run's file is whole";
  for (const auto& entry : fs::directory_iterator(out)) {
    EXPECT_NE(entry.path().extension(), ".partial") << entry.path() << " left behind";
  }

  make_room();
  EXPECT_EQ(
      run({"run", scene.string(), "--set", "excitation.frequency_Hz=240", "--out", out.string()}),
      0)
      << output();
  EXPECT_NE(read_text(out / "result.json"), previous);
  EXPECT_TRUE(fs::exists(out / "series.csv"));
}

TEST_F(FullDisk, AJobWhoseResultCannotBeStoredRunsAgainOnceThereIsRoom) {
  granudamp::testing::Server server(dir_, db_);
  ASSERT_GT(server.port(), 0) << server.errors();
  const auto http = server.client();
  const auto queued = answer_of(http->Post("/v1/runs", dem_scene().dump(), "application/json"));
  ASSERT_EQ(queued.status, 201) << queued.body;
  auto status = [&] { return answer_of(http->Get(queued.location)).doc().value("status", ""); };
  for (int i = 0; i < 600 && status() != "running"; ++i) std::this_thread::sleep_for(50ms);
  ASSERT_EQ(status(), "running");

  fill_disk();  // while the job runs: its result will find no room
  const std::string stopped = "stopped on a store error";
  for (int i = 0; i < 1200 && server.errors().find(stopped) == std::string::npos; ++i) {
    std::this_thread::sleep_for(100ms);
  }
  ASSERT_NE(server.errors().find(stopped), std::string::npos) << server.errors();
  EXPECT_EQ(answer_of(http->Get("/v1/health")).status, 200) << "reads go on";
  const std::string meanwhile = status();
  EXPECT_TRUE(meanwhile == "running" || meanwhile == "queued")
      << "neither failed nor succeeded while its result cannot be stored: " << meanwhile;

  make_room();
  const double room_unix_s =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  // Queued again by the pool that starts after the error, and run again: 120 s is far
  // above the few seconds the job takes.
  std::string now;
  for (int i = 0; i < 1200 && now != "succeeded"; ++i) {
    now = status();
    if (now != "succeeded") std::this_thread::sleep_for(100ms);
  }
  ASSERT_EQ(now, "succeeded") << server.errors();
  const json job = answer_of(http->Get(queued.location)).doc();
  EXPECT_GE(job["attempts"].get<int>(), 2) << job.dump();
  // Not left to its lease: the lease (30 s, renewed every 5 s) would hold the job at least
  // 25 s after the error; the pool after it takes the job back once a second.
  EXPECT_LT(job["started_unix_s"].get<double>() - room_unix_s, 20.0) << job.dump();
  const auto series = answer_of(http->Get(queued.location + "/series"));
  EXPECT_EQ(series.status, 200) << series.body;
  EXPECT_NE(stored_rows(db_).find("\nok|"), std::string::npos) << "integrity_check ok";
  server.process().signal(SIGTERM);
  EXPECT_EQ(server.process().wait(20s), 0) << server.errors();
}

}  // namespace
