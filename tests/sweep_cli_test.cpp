// `granudamp sweep` and `granudamp results` as real processes (GRANUDAMP_BINARY): the
// table and the database hint, resuming, refusals that queue nothing, SIGINT, and a
// kill -9 in the middle of a sweep, after which a restart loses no finished result and
// runs no finished job again.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "description_fixtures.hpp"
#include "granudamp_command.hpp"
#include "process.hpp"
#include "results/store.hpp"
#include "temp_dir_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using granudamp::results::JobRecord;
using granudamp::results::JobStatus;
using granudamp::results::Store;
using granudamp::testing::Finished;
using granudamp::testing::kQuick;
using granudamp::testing::Process;
using granudamp::testing::read_text;

std::string shell_word(const std::string& word) {
  return "'" + word + "'";
}

class SweepCli : public granudamp::testing::TempDirTest {
 protected:
  SweepCli() : TempDirTest("granudamp_sweep_cli_", "results.sqlite") {}

  fs::path write_sweep(const json& description) {
    const fs::path file = dir_ / "sweep.json";
    std::ofstream(file) << description.dump(2);
    return file;
  }

  // Runs `granudamp ARGS...` to its end (at most `timeout`).
  Finished granudamp(const std::vector<std::string>& args, std::chrono::seconds timeout = 120s) {
    return granudamp::testing::run_granudamp(args, dir_, timeout);
  }

  // Waits (up to a minute) until `done(store counts)` holds.
  template <class Predicate>
  void wait_for(std::int64_t sweep_id, Predicate done) {
    const auto deadline = Clock::now() + 60s;
    while (Clock::now() < deadline) {
      if (fs::exists(db_)) {
        Store store(db_);
        if (done(store.queue().counts(sweep_id))) return;
      }
      std::this_thread::sleep_for(20ms);
    }
    FAIL() << "the sweep did not get there within a minute";
  }
};

json zero_granule_sweep(const std::vector<double>& frequencies_Hz) {
  return {{"name", "closed form"},
          {"scene",
           {{"kind", "damper"},
            {"excitation", {{"acceleration_m_s2", 1.0}}},
            {"granules", {{"count", 0}, {"restitution", 0.5}}}}},
          {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", frequencies_Hz}}}}};
}

// Four granules of the quick scene: about 0.6 s a job on one core.
json tiny_dem_sweep(double duration_s, const std::vector<double>& accelerations) {
  return {{"name", "tiny"},
          {"scene", kQuick.string()},
          {"set", granudamp::testing::tiny_dem_set(duration_s)},
          {"axes", {{{"path", "excitation.acceleration_m_s2"}, {"values", accelerations}}}}};
}

TEST_F(SweepCli, PrintsTheTableAndAQueryThatWorks) {
  const fs::path sweep = write_sweep(zero_granule_sweep({80, 230, 315}));
  const Finished f = granudamp({"sweep", sweep.string(), "--db", db_});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  EXPECT_NE(f.out.find("excitation_frequency_Hz"), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("damping_effect_dB"), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("succeeded"), std::string::npos) << f.out;
  EXPECT_NE(f.err.find("3/3 done"), std::string::npos) << f.err;
  // The printed query, run as printed, answers from results_view.
  const std::size_t at = f.out.find("sqlite3 ");
  ASSERT_NE(at, std::string::npos) << f.out;
  const std::string query = f.out.substr(at, f.out.find('\n', at) - at);
  EXPECT_NE(query.find(db_), std::string::npos) << query;
  const std::string answer = (dir_ / "answer").string();
  ASSERT_EQ(std::system((query + " > " + shell_word(answer)).c_str()), 0) << query;
  std::istringstream rows(read_text(answer));
  std::vector<std::string> lines;
  for (std::string line; std::getline(rows, line);) lines.push_back(line);
  ASSERT_EQ(lines.size(), 3u) << read_text(answer);
  EXPECT_EQ(lines[0].substr(0, 5), "80.0|") << "frequency, then the damping effect";
}

TEST_F(SweepCli, ResultsPrintsJsonRowsWithNumbersAndCsv) {
  ASSERT_EQ(granudamp({"sweep", write_sweep(zero_granule_sweep({100, 200})).string(), "--db", db_})
                .exit_code,
            0);
  const Finished as_json = granudamp({"results", "--db", db_, "--sweep", "1", "--format", "json"});
  ASSERT_EQ(as_json.exit_code, 0) << as_json.err;
  const json rows = json::parse(as_json.out);
  ASSERT_TRUE(rows.is_array());
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[1]["excitation_frequency_Hz"], 200);
  EXPECT_TRUE(rows[0]["transmissibility_dB"].is_number());
  EXPECT_EQ(rows[0]["status"], "succeeded");
  EXPECT_EQ(rows[0]["reused"], 0);
  const Finished as_csv = granudamp({"results", "--db", db_, "--format", "csv"});
  ASSERT_EQ(as_csv.exit_code, 0) << as_csv.err;
  EXPECT_EQ(as_csv.out.substr(0, as_csv.out.find(',')), "job_id") << as_csv.out;
  EXPECT_EQ(std::count(as_csv.out.begin(), as_csv.out.end(), '\n'), 3);
  const Finished missing = granudamp({"results", "--db", (dir_ / "none.sqlite").string()});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_FALSE(fs::exists(dir_ / "none.sqlite")) << "asking does not create a database";
}

TEST_F(SweepCli, TheDatabaseDefaultsToGranudampDb) {
  const fs::path sweep = write_sweep(zero_granule_sweep({100}));
  const std::string command = "cd " + shell_word(dir_.string()) +
                              " && GRANUDAMP_DB=" + shell_word(db_) + " '" + GRANUDAMP_BINARY +
                              "' sweep " + shell_word(sweep.string()) + " >/dev/null 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0);
  EXPECT_TRUE(fs::exists(db_));
  EXPECT_FALSE(fs::exists(dir_ / "granudamp.sqlite"));
}

TEST_F(SweepCli, AnInvalidSweepIsRefusedWithItsPointerAndQueuesNothing) {
  json description = zero_granule_sweep({100, 200});
  description["axes"].push_back({{"path", "excitation.frequency_hz"}, {"values", {1}}});
  const Finished f = granudamp({"sweep", write_sweep(description).string(), "--db", db_});
  EXPECT_EQ(f.exit_code, 2);
  EXPECT_NE(f.err.find("/axes/1/path"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("frequency_Hz"), std::string::npos) << "what is accepted: " << f.err;
  EXPECT_FALSE(fs::exists(db_)) << "refused before the database was opened";
}

// The same path on two axes once reached the store and exited 3 with SQLite's "UNIQUE
// constraint failed": it is the description's mistake, exit 2 naming the first axis.
TEST_F(SweepCli, TheSameFieldOnTwoAxesIsRefusedNamingBoth) {
  json description = zero_granule_sweep({100, 200});
  description["axes"].push_back({{"path", "excitation.frequency_Hz"}, {"values", {100, 300}}});
  const Finished f = granudamp({"sweep", write_sweep(description).string(), "--db", db_});
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("/axes/0/path"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("/axes/1"), std::string::npos) << "which axis repeats it: " << f.err;
  EXPECT_EQ(f.err.find("UNIQUE"), std::string::npos) << f.err;
  EXPECT_FALSE(fs::exists(db_)) << "refused before the database was opened";
}

TEST_F(SweepCli, AJobTheEngineWouldRefuseIsRefusedBeforeAnythingIsQueued) {
  // 1e-4 s is far above the stability bound of lead granules (~2e-6 s); the job without
  // granules has no bound and could run, but the sweep is refused whole.
  json description = tiny_dem_sweep(0.01, {1.0});
  description["set"]["numerics.time_step_s"] = 1e-4;
  description["axes"].push_back({{"path", "granules.count"}, {"values", {0, 4}}});
  const Finished f = granudamp({"sweep", write_sweep(description).string(), "--db", db_});
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("/set/numerics.time_step_s"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("job 2 of 2 (excitation.acceleration_m_s2 = 1, granules.count = 4) cannot"),
            std::string::npos)
      << f.err;
  EXPECT_NE(f.err.find("stability bound"), std::string::npos) << f.err;
  EXPECT_FALSE(fs::exists(db_)) << "refused before the database was opened";
}

// A packing file is read when the job runs: its granule 1.5 mm in radius at r = 10 mm
// fits the 40 mm bore of job 1 but not the 10 mm bore of job 2.
json sweep_whose_second_job_fails(const fs::path& dir) {
  const fs::path packing = dir / "pack.csv";
  std::ofstream(packing) << "0.01 0 0.05 0.0015\n";
  return {{"name", "packing"},
          {"scene", granudamp::testing::packing_file_scene(packing)},
          {"axes", {{{"path", "link.inner_diameter_m"}, {"values", {0.04, 0.01}}}}}};
}

TEST_F(SweepCli, AFailedJobMakesTheExitCodeOneAndIsListedWithItsError) {
  const json description = sweep_whose_second_job_fails(dir_);
  const Finished f = granudamp({"sweep", write_sweep(description).string(), "--db", db_});
  EXPECT_EQ(f.exit_code, 1) << f.err;
  EXPECT_NE(f.out.find("job 2 failed: "), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("/granules/packing_file"), std::string::npos) << f.out;
  Store store(db_);
  EXPECT_EQ(store.queue().counts(1).succeeded, 1);
  EXPECT_EQ(store.queue().counts(1).failed, 1);
}

TEST_F(SweepCli, ResultsAsJsonGiveAFailedJobItsStoredError) {
  // Job 2's packing does not fit its 10 mm bore, which only the run finds out.
  const json description = sweep_whose_second_job_fails(dir_);
  ASSERT_EQ(granudamp({"sweep", write_sweep(description).string(), "--db", db_}).exit_code, 1);
  const std::string stored = Store(db_).queue().jobs(1).at(1).error;
  ASSERT_NE(stored.find("/granules/packing_file"), std::string::npos) << stored;

  const Finished as_json = granudamp({"results", "--db", db_, "--sweep", "1", "--format", "json"});
  ASSERT_EQ(as_json.exit_code, 0) << as_json.err;
  const json rows = json::parse(as_json.out);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0]["status"], "succeeded");
  EXPECT_TRUE(rows[0]["error"].is_null()) << rows[0].dump();
  EXPECT_EQ(rows[1]["status"], "failed");
  EXPECT_EQ(rows[1]["error"], stored) << "the error the store holds, word for word";
}

TEST_F(SweepCli, AnExcitationShorterThanItsMeasurementWindowIsRefusedBeforeAnythingIsQueued) {
  // Two cycles at 230 Hz are 8.7 ms (T = 1/f); 5 ms of excitation cannot hold them. The
  // job without granules is the closed form, which measures nothing, but the sweep is
  // refused whole.
  json description = tiny_dem_sweep(0.005, {1.0});
  description["axes"].push_back({{"path", "granules.count"}, {"values", {0, 4}}});
  const Finished f = granudamp({"sweep", write_sweep(description).string(), "--db", db_});
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("/set/numerics.duration_s"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("job 2 of 2"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("shorter than the measurement window of 2 cycles"), std::string::npos)
      << f.err;
  EXPECT_FALSE(fs::exists(db_)) << "refused before the database was opened";
}

TEST_F(SweepCli, SigintReleasesTheRunningJobsAndTheNextStartResumes) {
  const fs::path sweep = write_sweep(tiny_dem_sweep(5.0, {0.5, 1.0, 2.0}));
  Process p({"sweep", sweep.string(), "--db", db_, "--workers", "2"}, dir_ / "out", dir_ / "err");
  wait_for(1, [](const auto& c) { return c.running == 2; });
  std::this_thread::sleep_for(300ms);
  p.signal(SIGINT);
  EXPECT_EQ(p.wait(5s), 128 + SIGINT) << read_text(dir_ / "err");
  EXPECT_NE(read_text(dir_ / "err").find("resume"), std::string::npos) << read_text(dir_ / "err");
  Store store(db_);
  EXPECT_EQ(store.queue().counts(1).queued, 3);
  EXPECT_EQ(store.queue().counts(1).running, 0);
}

// The fault test. The sweep's jobs take ~0.6 s each; the process is killed once
// three have succeeded, with (normally) two more mid-run.
TEST_F(SweepCli, KillMinus9LosesNoFinishedResultAndRunsNoFinishedJobAgain) {
  std::vector<double> accelerations;
  for (int i = 1; i <= 12; ++i) accelerations.push_back(0.25 * i);
  const fs::path sweep = write_sweep(tiny_dem_sweep(0.01, accelerations));
  const std::vector<std::string> command = {"sweep", sweep.string(), "--db", db_, "--workers", "2"};
  {
    Process first(command, dir_ / "out", dir_ / "err");
    wait_for(1, [](const auto& c) { return c.succeeded >= 3; });
    first.signal(SIGKILL);
    ASSERT_EQ(first.wait(5s), 128 + SIGKILL);
  }

  // What the killed process left: finished jobs, and jobs it was running.
  std::map<std::int64_t, JobRecord> before;
  int succeeded_before = 0, running_before = 0;
  {
    Store store(db_);
    for (const JobRecord& job : store.queue().jobs(1)) {
      before[job.job_id] = job;
      succeeded_before += job.status == JobStatus::succeeded;
      running_before += job.status == JobStatus::running;
      if (job.status == JobStatus::succeeded) {
        EXPECT_TRUE(store.results().result_json(job.job_id)) << "job " << job.job_id;
      }
    }
  }
  ASSERT_EQ(before.size(), 12u);
  RecordProperty("succeeded_at_kill", succeeded_before);
  RecordProperty("running_at_kill", running_before);
  ASSERT_GE(succeeded_before, 3);
  ASSERT_LT(succeeded_before, 12) << "the kill came after the end; nothing to resume";

  const auto restarted = Clock::now();
  const Finished second = granudamp(command);
  const double restart_s = std::chrono::duration<double>(Clock::now() - restarted).count();
  ASSERT_EQ(second.exit_code, 0) << second.err;
  // The dead process's jobs were requeued at once, not after their 30 s leases.
  EXPECT_LT(restart_s, 25.0);
  EXPECT_NE(second.err.find(std::to_string(succeeded_before) + " already succeeded"),
            std::string::npos)
      << second.err;

  Store store(db_);
  const std::vector<JobRecord> after = store.queue().jobs(1);
  ASSERT_EQ(after.size(), 12u) << "no job forgotten, none added";
  int ran_again = 0;
  for (const JobRecord& job : after) {
    const JobRecord& old = before.at(job.job_id);
    ASSERT_EQ(job.status, JobStatus::succeeded) << "job " << job.job_id << ": " << job.error;
    EXPECT_TRUE(store.results().result_json(job.job_id)) << "job " << job.job_id;
    if (old.status == JobStatus::succeeded) {
      // Finished before the kill: untouched since.
      EXPECT_EQ(job.attempts, old.attempts) << "job " << job.job_id;
      EXPECT_EQ(job.finished_unix_s, old.finished_unix_s) << "job " << job.job_id;
      EXPECT_EQ(store.results().result_json(job.job_id), store.results().result_json(old.job_id));
    } else if (old.status == JobStatus::running) {
      EXPECT_EQ(job.attempts, 2) << "killed mid-run, run once more: job " << job.job_id;
      ++ran_again;
    } else {
      EXPECT_EQ(job.attempts, 1) << "job " << job.job_id;
    }
  }
  EXPECT_EQ(ran_again, running_before);
  EXPECT_EQ(store.results().results_table(1).rows.size(), 12u);
}

TEST_F(SweepCli, RunningTheSameSweepAgainKeepsWhatIsDone) {
  const fs::path sweep = write_sweep(zero_granule_sweep({100, 200, 300}));
  ASSERT_EQ(granudamp({"sweep", sweep.string(), "--db", db_}).exit_code, 0);
  const Finished again = granudamp({"sweep", sweep.string(), "--db", db_});
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_NE(again.err.find("3 jobs, 3 already succeeded"), std::string::npos) << again.err;
  Store store(db_);
  for (const JobRecord& job : store.queue().jobs(1)) EXPECT_EQ(job.attempts, 1);
}

}  // namespace
