// Checkpoints of `granudamp sweep` jobs as real processes and real signals: a worker
// killed with kill -9 in the middle of settling or of the excitation, or stopped with
// SIGTERM, and then the same command again, ends with the result of a run never
// interrupted, bit for bit (one engine thread both times), and the run after the kill
// starts at the checkpoint's step rather than at the first; a checkpoint with a changed
// byte is dropped, said on stderr, and the job runs from its start to the same result;
// SIGTERM of `granudamp serve` and a restart of it resume alike.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "description_fixtures.hpp"
#include "granudamp_command.hpp"
#include "process.hpp"
#include "results/store.hpp"
#include "resumed_result.hpp"
#include "serve_process.hpp"
#include "temp_dir_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using granudamp::results::JobStatus;
using granudamp::results::Store;
using granudamp::results::StoredCheckpoint;
using granudamp::testing::Finished;
using granudamp::testing::kQuick;
using granudamp::testing::Process;
using granudamp::testing::read_text;

json one_job_sweep() {
  return granudamp::testing::checkpointed_job_sweep(json::parse(read_text(kQuick)));
}

class CheckpointCli : public granudamp::testing::TempDirTest {
 protected:
  CheckpointCli() : TempDirTest("granudamp_checkpoint_cli_", "results.sqlite") {}

  void SetUp() override {
    TempDirTest::SetUp();
    sweep_ = (dir_ / "sweep.json").string();
    std::ofstream(sweep_) << one_job_sweep().dump(2);
  }

  std::vector<std::string> command(const std::string& db, double interval_s) const {
    return {"sweep", sweep_, "--db", db, "--workers", "1", "--threads-per-job", "1",
            "--checkpoint-interval-s", std::to_string(interval_s)};
  }

  Finished run_to_end(const std::vector<std::string>& args) {
    return granudamp::testing::run_granudamp(args, dir_, 300s);
  }

  // The job's result and series from a run never interrupted, in a store of its own.
  void run_reference() {
    const std::string db = (dir_ / "reference.sqlite").string();
    const Finished f = run_to_end(command(db, 1e6));
    ASSERT_EQ(f.exit_code, 0) << f.err;
    Store store(db);
    reference_ = json::parse(*store.results().result_json(1));
    reference_series_ = store.results().series(1);
    ASSERT_FALSE(reference_series_.empty());
  }

  // Waits (at most two minutes) for the job's checkpoint of `phase` at a step past
  // `after_step`; returns it.
  std::optional<StoredCheckpoint> wait_for_checkpoint(const std::string& phase, long after_step) {
    const auto deadline = Clock::now() + 120s;
    while (Clock::now() < deadline) {
      if (fs::exists(db_)) {
        Store store(db_);
        if (auto c = store.checkpoints().find(1); c && c->phase == phase && c->step > after_step)
          return c;
      }
      std::this_thread::sleep_for(10ms);
    }
    return std::nullopt;
  }

  std::optional<StoredCheckpoint> stored_checkpoint() {
    Store store(db_);
    return store.checkpoints().find(1);
  }

  // The stored result equals the reference in everything but what measures the process
  // (wall times, the rate, the step it resumed at); the series bit for bit.
  void expect_reference_result(long resumed_at_step) {
    Store store(db_);
    granudamp::testing::expect_resumed_to_reference(store, resumed_at_step, reference_,
                                                    reference_series_);
  }

  // kill -9 once the job has a checkpoint of `phase`; then the same command to its end.
  void kill_in(const std::string& phase) {
    run_reference();
    const long settle_steps = reference_.at("settle").at("steps").get<long>();
    std::optional<StoredCheckpoint> seen;
    {
      Process p(command(db_, 0.2), dir_ / "out", dir_ / "err");
      // Well into the phase: settling's second half, when the bed has landed and rests on
      // its contacts (the granules fall for about its first third), or the excitation past
      // its first checkpoints.
      seen = wait_for_checkpoint(phase, phase == "excite" ? settle_steps + 2000 : settle_steps / 2);
      p.signal(SIGKILL);
      ASSERT_EQ(p.wait(10s), 128 + SIGKILL);
    }
    ASSERT_TRUE(seen) << "no checkpoint of " << phase << "; stderr: " << read_text(dir_ / "err");
    const std::optional<StoredCheckpoint> latest = stored_checkpoint();
    ASSERT_TRUE(latest);
    ASSERT_EQ(latest->phase, phase) << "the kill came after the phase ended";
    ASSERT_GE(latest->step, seen->step);
    RecordProperty("checkpoint_step", static_cast<int>(latest->step));
    RecordProperty("checkpoint_bytes", static_cast<int>(latest->blob.size()));

    const Finished again = run_to_end(command(db_, 0.2));
    ASSERT_EQ(again.exit_code, 0) << again.err;
    EXPECT_NE(again.err.find("job 1: resuming from its checkpoint at step " +
                             std::to_string(latest->step) + " (" + phase + ")"),
              std::string::npos)
        << again.err;
    expect_reference_result(latest->step);
  }

  std::string sweep_;
  json reference_;
  std::vector<double> reference_series_;
};

TEST_F(CheckpointCli, KilledMidExcitationResumesFromItsCheckpointToTheUninterruptedResult) {
  kill_in("excite");
}

TEST_F(CheckpointCli, KilledMidSettlingResumesFromItsCheckpointToTheUninterruptedResult) {
  kill_in("settle");
}

// No checkpoint falls due by time (the interval is longer than the run): the one the
// restart resumes from is the one written as SIGTERM stopped the worker, about 40 % of the
// way through the job by the reference run's wall time (settling or exciting: either
// phase's checkpoint serves; early enough that a faster second run is still running).
TEST_F(CheckpointCli, SigtermWritesACheckpointThatTheNextStartResumesFrom) {
  run_reference();
  const double job_s = reference_.at("wall_time_s").get<double>();
  {
    Process p(command(db_, 1e6), dir_ / "out", dir_ / "err");
    const auto deadline = Clock::now() + 120s;
    while (Clock::now() < deadline) {
      if (fs::exists(db_)) {
        Store store(db_);
        const auto job = store.queue().job(1);
        if (job && job->status == JobStatus::running) break;
      }
      std::this_thread::sleep_for(10ms);
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(0.4 * job_s));
    EXPECT_FALSE(stored_checkpoint()) << "written before it was due";
    p.signal(SIGTERM);
    ASSERT_EQ(p.wait(20s), 128 + SIGTERM) << read_text(dir_ / "err");
  }
  const std::optional<StoredCheckpoint> at_stop = stored_checkpoint();
  ASSERT_TRUE(at_stop) << "the job ended before the signal? " << read_text(dir_ / "err");
  EXPECT_GT(at_stop->step, 0);
  RecordProperty("checkpoint_phase", at_stop->phase);
  const Finished again = run_to_end(command(db_, 1e6));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  expect_reference_result(at_stop->step);
}

// A changed byte (here in the middle of the stored checkpoint) is caught by the
// checkpoint's checksum: dropped with a line on stderr, and the job runs from its start.
TEST_F(CheckpointCli, ACheckpointWithAChangedByteIsDroppedAndTheJobRunsFromItsStart) {
  run_reference();
  {
    Process p(command(db_, 0.2), dir_ / "out", dir_ / "err");
    ASSERT_TRUE(wait_for_checkpoint("settle", 0)) << read_text(dir_ / "err");
    p.signal(SIGKILL);
    ASSERT_EQ(p.wait(10s), 128 + SIGKILL);
  }
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(db_.c_str(), &db), SQLITE_OK);
    std::optional<StoredCheckpoint> c = stored_checkpoint();
    ASSERT_TRUE(c);
    std::string blob = c->blob;
    blob[blob.size() / 2] = static_cast<char>(blob[blob.size() / 2] ^ 0x10);
    sqlite3_stmt* update = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db, "UPDATE checkpoints SET blob = ?1 WHERE job_id = 1", -1,
                                 &update, nullptr),
              SQLITE_OK);
    sqlite3_bind_blob(update, 1, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
    ASSERT_EQ(sqlite3_step(update), SQLITE_DONE);
    sqlite3_finalize(update);
    sqlite3_close(db);
  }
  const Finished again = run_to_end(command(db_, 1e6));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.err.find("job 1: its checkpoint is dropped and the job runs from its start: "
                           "the checkpoint fails its checksum"),
            std::string::npos)
      << again.err;
  expect_reference_result(0);
}

// granudamp serve's pool is the sweep's LocalScheduler: SIGTERM of the server writes the
// running job's checkpoint, and the server started again resumes the job from it. The signal
// comes at a step the job has reached, whatever the machine's load: the server stops itself
// after its first checkpoint in the excitation (GRANUDAMP_WORKER_PAUSE_FILE,
// sweeper/scheduling/job_runner.hpp; checkpoints every 0.05 s), and is signalled stopped.
// (It slept 40 % of the reference's wall time before, and under the sanitizers on a loaded
// machine the job once ended first.)
TEST_F(CheckpointCli, SigtermOfServeWritesACheckpointThatTheRestartedServerResumesFrom) {
  run_reference();
  const fs::path pause_file = dir_ / "paused";
  long paused_step = 0;
  {
    setenv("GRANUDAMP_WORKER_PAUSE_FILE", pause_file.c_str(), 1);
    setenv("GRANUDAMP_WORKER_PAUSE_PHASE", "excite", 1);
    granudamp::testing::Server server(dir_, db_, {"--checkpoint-interval-s", "0.05"});
    unsetenv("GRANUDAMP_WORKER_PAUSE_FILE");
    unsetenv("GRANUDAMP_WORKER_PAUSE_PHASE");
    ASSERT_GT(server.port(), 0) << server.errors();
    const httplib::Result posted =
        server.client()->Post("/v1/sweeps", one_job_sweep().dump(), "application/json");
    ASSERT_TRUE(posted);
    ASSERT_EQ(posted->status, 201) << posted->body;
    // Paused: the file says where, and /proc says the process is stopped (state T).
    const auto deadline = Clock::now() + 240s;
    bool stopped = false;
    while (Clock::now() < deadline && !stopped) {
      std::this_thread::sleep_for(10ms);
      if (!fs::exists(pause_file)) continue;
      const std::string stat =
          read_text(fs::path("/proc") / std::to_string(server.process().pid()) / "stat");
      const std::size_t name_end = stat.rfind(')');
      stopped = name_end != std::string::npos && stat.compare(name_end, 3, ") T") == 0;
    }
    ASSERT_TRUE(stopped) << "the server did not pause after a checkpoint: " << server.errors();
    std::istringstream said(read_text(pause_file));
    long pid = 0;
    said >> pid >> paused_step;
    ASSERT_EQ(pid, server.process().pid());
    ASSERT_GT(paused_step, 0);
    server.process().signal(SIGTERM);  // pending while stopped,
    server.process().signal(SIGCONT);  // handled once it goes on
    ASSERT_EQ(server.process().wait(60s), 0) << server.errors();
  }
  const std::optional<StoredCheckpoint> at_stop = stored_checkpoint();
  ASSERT_TRUE(at_stop) << "no checkpoint after SIGTERM of the server";
  EXPECT_GE(at_stop->step, paused_step) << "the signal's checkpoint is at or past the pause";
  EXPECT_EQ(at_stop->phase, "excite");
  RecordProperty("checkpoint_phase", at_stop->phase);
  {
    granudamp::testing::Server again(dir_, db_);
    ASSERT_GT(again.port(), 0) << again.errors();
    const auto deadline = Clock::now() + 120s;
    while (Clock::now() < deadline) {
      Store store(db_);
      if (store.queue().job(1)->status == JobStatus::succeeded) break;
      std::this_thread::sleep_for(20ms);
    }
    EXPECT_NE(again.errors().find("job 1: resuming from its checkpoint at step " +
                                  std::to_string(at_stop->step)),
              std::string::npos)
        << again.errors();
    again.process().signal(SIGTERM);
    EXPECT_EQ(again.process().wait(20s), 0);
  }
  expect_reference_result(at_stop->step);
}

// serve --checkpoint-interval-s: its pool checkpoints at that interval (at the default
// 300 s this few-second job would have none), and GET /v1/jobs/1 shows the latest while
// the job runs (what the dashboard's job page shows) and null once its result is stored.
TEST_F(CheckpointCli, ServeCheckpointsAtItsIntervalAndTheJobShowsItsLatestCheckpoint) {
  granudamp::testing::Server server(dir_, db_, {"--checkpoint-interval-s", "0.2"});
  ASSERT_GT(server.port(), 0) << server.errors();
  auto client = server.client();
  const httplib::Result posted =
      client->Post("/v1/sweeps", one_job_sweep().dump(), "application/json");
  ASSERT_TRUE(posted);
  ASSERT_EQ(posted->status, 201) << posted->body;
  json shown;
  const auto deadline = Clock::now() + 120s;
  while (Clock::now() < deadline) {
    const httplib::Result r = client->Get("/v1/jobs/1");
    ASSERT_TRUE(r);
    shown = json::parse(r->body);
    if (shown["status"] == "running" && shown["checkpoint"].is_object()) break;
    if (shown["status"] == "succeeded") break;
    std::this_thread::sleep_for(10ms);
  }
  ASSERT_TRUE(shown["checkpoint"].is_object())
      << "no checkpoint shown while running: " << shown.dump();
  const json& c = shown["checkpoint"];
  EXPECT_GT(c["step"].get<long>(), 0);
  EXPECT_TRUE(c["phase"] == "settle" || c["phase"] == "excite") << c.dump();
  // A worker of this server's pool wrote it ("HOST:PID:POOL:wN").
  std::ostringstream pid;
  pid << ':' << server.process().pid() << ':';
  EXPECT_NE(c["worker"].get<std::string>().find(pid.str()), std::string::npos) << c.dump();
  // Written moments ago by this server (the job began seconds ago).
  const double now_unix_s =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  EXPECT_LE(c["written_unix_s"].get<double>(), now_unix_s + 1);
  EXPECT_GE(c["written_unix_s"].get<double>(), shown["started_unix_s"].get<double>());
  json finished;
  while (Clock::now() < deadline) {
    finished = json::parse(client->Get("/v1/jobs/1")->body);
    if (finished["status"] == "succeeded") break;
    std::this_thread::sleep_for(20ms);
  }
  EXPECT_EQ(finished["status"], "succeeded") << finished.dump();
  EXPECT_TRUE(finished["checkpoint"].is_null()) << "deleted with the stored result";
  server.process().signal(SIGTERM);
  EXPECT_EQ(server.process().wait(20s), 0);
}

}  // namespace
