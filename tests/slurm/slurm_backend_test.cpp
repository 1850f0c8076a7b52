// The Slurm backend (sweeper/scheduling/slurm_scheduler.hpp) against a real single-node Slurm that
// ctest brings up before these tests (scripts/slurm-up.sh, as root; fixture
// slurm_cluster) and stops after them. Every owner here is a real `granudamp sweep
// --scheduler slurm` process; tasks are killed with the real scancel and the owner with a
// real SIGKILL; a task's time limit and its warning signal are Slurm's own. Where the
// cluster could not be brought up (not root), each test says why and skips.
// First, before httplib.h, whose <resolv.h> defines _res, a parameter name in Eigen's
// templates (which the engine's headers include).
// clang-format off
#include "sweeper/sweeps/settled_beds.hpp"
// clang-format on
#include <gtest/gtest.h>
#include <httplib.h>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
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
using granudamp::results::JobRecord;
using granudamp::results::JobStatus;
using granudamp::results::Store;
using granudamp::testing::Finished;
using granudamp::testing::kQuick;
using granudamp::testing::Process;
using granudamp::testing::read_text;
using granudamp::testing::zero_granule_sweep;

// stdout of a shell command line (for squeue and scancel, as a user would type them).
std::string shell(const std::string& command) {
  std::string out;
  if (FILE* pipe = popen((command + " 2>&1").c_str(), "r")) {
    char buffer[512];
    while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) out += buffer;
    pclose(pipe);
  }
  return out;
}

// Rows of a query on the database, each column as text ("NULL" for NULL).
std::vector<std::vector<std::string>> query(const std::string& db, const std::string& sql) {
  sqlite3* handle = nullptr;
  std::vector<std::vector<std::string>> rows;
  if (sqlite3_open_v2(db.c_str(), &handle, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
    sqlite3_busy_timeout(handle, 5000);
    sqlite3_stmt* statement = nullptr;
    if (sqlite3_prepare_v2(handle, sql.c_str(), -1, &statement, nullptr) == SQLITE_OK) {
      while (sqlite3_step(statement) == SQLITE_ROW) {
        auto& row = rows.emplace_back();
        for (int i = 0; i < sqlite3_column_count(statement); ++i) {
          const auto* text = sqlite3_column_text(statement, i);
          row.push_back(text ? reinterpret_cast<const char*>(text) : "NULL");
        }
      }
    }
    sqlite3_finalize(statement);
  }
  sqlite3_close(handle);
  return rows;
}

// Four granules of the quick scene; the accelerations share one settle key.
json tiny_dem_sweep(double duration_s, const std::vector<double>& accelerations) {
  return {{"name", "tiny"},
          {"scene", kQuick.string()},
          {"set", granudamp::testing::tiny_dem_set(duration_s)},
          {"axes", {{{"path", "excitation.acceleration_m_s2"}, {"values", accelerations}}}}};
}

class SlurmBackend : public granudamp::testing::TempDirTest {
 protected:
  SlurmBackend() : TempDirTest("granudamp_slurm_", "results.sqlite") {}

  void SetUp() override {
    const char* cluster = std::getenv("GRANUDAMP_SLURM_DIR");
    if (cluster == nullptr)
      GTEST_SKIP() << "no Slurm cluster: GRANUDAMP_SLURM_DIR is not set (ctest sets it)";
    const fs::path dir = cluster;
    if (fs::exists(dir / "unavailable")) {
      GTEST_SKIP() << "Slurm could not be brought up here: " << read_text(dir / "unavailable");
    }
    if (!fs::exists(dir / "slurm.conf")) {
      GTEST_SKIP() << "no Slurm cluster: " << dir << " has no slurm.conf (scripts/slurm-up.sh)";
    }
    setenv("SLURM_CONF", (dir / "slurm.conf").c_str(), 1);
    TempDirTest::SetUp();
    spool_ = dir_ / "spool";
  }

  fs::path write_sweep(const json& description) {
    const fs::path file = dir_ / "sweep.json";
    std::ofstream(file) << description.dump(2);
    return file;
  }

  // `granudamp sweep FILE --scheduler slurm ...` with the test's short intervals.
  std::vector<std::string> sweep_args(const fs::path& sweep,
                                      const std::vector<std::string>& more = {}) {
    std::vector<std::string> args = {
        "sweep",   sweep.string(),  "--db",     db_,   "--scheduler",      "slurm",
        "--spool", spool_.string(), "--poll-s", "0.2", "--result-grace-s", "1"};
    args.insert(args.end(), more.begin(), more.end());
    return args;
  }

  // Runs `granudamp ARGS...` to its end (at most `timeout`).
  Finished granudamp(const std::vector<std::string>& args, std::chrono::seconds timeout = 120s) {
    return granudamp::testing::run_granudamp(args, dir_, timeout);
  }

  // Waits (up to `within`) until `done()` holds.
  template <class Predicate>
  bool wait_until(Predicate done, std::chrono::seconds within = 60s) {
    const auto deadline = Clock::now() + within;
    while (Clock::now() < deadline) {
      if (done()) return true;
      std::this_thread::sleep_for(50ms);
    }
    return false;
  }

  // The Slurm task of each job, as the store recorded it ("ARRAY_INDEX").
  std::vector<std::string> recorded_tasks() {
    std::vector<std::string> tasks;
    for (const auto& row : query(db_, "SELECT task FROM slurm_tasks ORDER BY job_id")) {
      tasks.push_back(row[0]);
    }
    return tasks;
  }

  // squeue's state of a task ("RUNNING", ...), "" if squeue does not show it.
  static std::string state_of(const std::string& task) {
    std::string out = shell("squeue --noheader --array --states=all --format=%T --jobs=" + task);
    while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
    return out.find("Invalid") != std::string::npos ? "" : out;
  }

  // The first job's task once squeue shows it running and its worker has begun the run
  // ("" if not within a minute). squeue says RUNNING from the allocation on, before the
  // node has launched the batch script; a scancel then can cross the launch and the task
  // run to its end (CI once saw it: one attempt, the task COMPLETING). The worker writes
  // its progress file as its run begins (engine/run_setup.cpp reports step 0), so from
  // then on a scancel finds the worker's process.
  std::string running_task() {
    const auto deadline = Clock::now() + 60s;
    const fs::path progress = spool_ / "progress" / "job-1";
    while (Clock::now() < deadline) {
      const std::vector<std::string> tasks = recorded_tasks();
      if (!tasks.empty() && state_of(tasks.front()) == "RUNNING" && fs::exists(progress)) {
        return tasks.front();
      }
      std::this_thread::sleep_for(50ms);
    }
    return "";
  }

  fs::path spool_;
};

// transmissibility_dB of each job, in job order, as results_view shows it.
std::vector<std::string> transmissibilities(const std::string& db) {
  std::vector<std::string> values;
  for (const auto& row :
       query(db, "SELECT transmissibility_dB FROM results_view ORDER BY job_id")) {
    values.push_back(row[0]);
  }
  return values;
}

// Results of the same sweep run by local workers, by job index: a job gives the same
// output wherever it runs (sweeper/scheduling/job_runner.hpp), so they must agree exactly.
std::vector<std::string> local_transmissibilities(const fs::path& dir, const fs::path& sweep) {
  const std::string db = (dir / "local.sqlite").string();
  Process p({"sweep", sweep.string(), "--db", db}, dir / "local.out", dir / "local.err");
  if (p.wait(120s) != 0) return {"local run failed: " + read_text(dir / "local.err")};
  return transmissibilities(db);
}

TEST_F(SlurmBackend, ClosedFormSweepRunsAsOneArrayAndMatchesLocalWorkers) {
  const fs::path sweep = write_sweep(zero_granule_sweep("closed form", {80, 230, 315, 400}));
  const Finished f = granudamp(sweep_args(sweep, {"--workers", "2"}));
  ASSERT_EQ(f.exit_code, 0) << f.err;
  Store store(db_);
  const std::vector<JobRecord> jobs = store.queue().jobs(1);
  ASSERT_EQ(jobs.size(), 4u);
  for (const JobRecord& job : jobs) {
    EXPECT_EQ(job.status, JobStatus::succeeded) << job.error;
    EXPECT_EQ(job.attempts, 1);
    EXPECT_EQ(job.worker, "slurm");
  }
  // One array of four tasks, each job its own task.
  const std::vector<std::string> tasks = recorded_tasks();
  ASSERT_EQ(tasks.size(), 4u);
  std::set<std::string> arrays, distinct(tasks.begin(), tasks.end());
  for (const std::string& t : tasks) arrays.insert(t.substr(0, t.find('_')));
  EXPECT_EQ(arrays.size(), 1u);
  EXPECT_EQ(distinct.size(), 4u);
  EXPECT_EQ(state_of(tasks[0]), "COMPLETED");
  EXPECT_NE(f.err.find("4 tasks in 1 arrays submitted"), std::string::npos) << f.err;
  // Bit for bit what local workers store (shortest round-trip text of each double).
  EXPECT_EQ(transmissibilities(db_), local_transmissibilities(dir_, sweep));
  // The spool keeps nothing of a job that succeeded but its log-free trace.
  EXPECT_TRUE(fs::is_empty(spool_ / "results"));
  EXPECT_TRUE(fs::is_empty(spool_ / "tasks"));
}

TEST_F(SlurmBackend, DemJobsWithOneSettleKeyWaitForOneSettleTask) {
  const fs::path sweep = write_sweep(tiny_dem_sweep(0.01, {1.0, 2.0, 3.0}));
  const Finished f = granudamp(sweep_args(sweep, {"--workers", "2"}));
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const auto rows = query(db_,
                          "SELECT t.settle_task, j.status, j.settle_key FROM slurm_tasks t "
                          "JOIN jobs j ON j.id = t.job_id ORDER BY j.id");
  ASSERT_EQ(rows.size(), 3u);
  for (const auto& row : rows) {
    EXPECT_NE(row[0], "NULL") << "each job waited for a settle task";
    EXPECT_EQ(row[0], rows[0][0]) << "one settle task for the one key";
    EXPECT_EQ(row[1], "succeeded");
  }
  EXPECT_EQ(state_of(rows[0][0]), "COMPLETED");
  // The bed is in the spool and, for later runs, in the store.
  EXPECT_TRUE(fs::exists(spool_ / "beds" / (rows[0][2] + ".bed")));
  EXPECT_EQ(query(db_, "SELECT count(*) FROM settled_beds")[0][0], "1");
  EXPECT_NE(f.err.find("4 tasks in 2 arrays submitted"), std::string::npos) << f.err;
  // The same figures as local workers, who share the bed in memory.
  EXPECT_EQ(transmissibilities(db_), local_transmissibilities(dir_, sweep));
}

TEST_F(SlurmBackend, TaskKilledWithScancelIsSubmittedAgainAndStoredOnce) {
  // One job of several seconds (3 s simulated), so that it is caught running: at 0.1 s
  // it once ended, on a quiet machine, before the scancel reached it, and at 0.3 s too
  // once the engine stopped opening an OpenMP region per loop (docs/performance.md
  // "Small beds").
  const fs::path sweep = write_sweep(tiny_dem_sweep(3.0, {2.0}));
  Process owner(sweep_args(sweep, {"--no-settle-sharing"}), dir_ / "out", dir_ / "err");
  const std::string first = running_task();
  ASSERT_FALSE(first.empty()) << read_text(dir_ / "err");
  // scancel prints nothing when it has sent the cancel (an error names the task).
  ASSERT_EQ(shell("scancel " + first), "");
  ASSERT_EQ(owner.wait(120s), 0) << read_text(dir_ / "err");
  Store store(db_);
  const std::optional<JobRecord> job = store.queue().job(1);
  ASSERT_TRUE(job);
  EXPECT_EQ(job->status, JobStatus::succeeded) << job->error;
  EXPECT_EQ(job->attempts, 2) << "the cancelled task, then the one that succeeded";
  const std::vector<std::string> tasks = recorded_tasks();
  ASSERT_EQ(tasks.size(), 1u);
  EXPECT_NE(tasks[0], first) << "the job's row names the task that ran it";
  EXPECT_EQ(state_of(first), "CANCELLED");
  EXPECT_EQ(query(db_, "SELECT count(*) FROM results")[0][0], "1");
  EXPECT_EQ(
      query(db_, "SELECT count(*) FROM result_scalars WHERE name = 'transmissibility_dB'")[0][0],
      "1");
  EXPECT_TRUE(fs::exists(spool_ / "logs" / (first + ".log"))) << "the lost task's log is kept";
}

TEST_F(SlurmBackend, OwnerKilledMidSweepAndRestartedLosesNothingAndRunsNothingTwice) {
  const fs::path sweep = write_sweep(zero_granule_sweep("killed owner", {80, 150, 230, 315, 400}));
  {
    // One task at a time (%1): the sweep takes a few seconds of Slurm's scheduling.
    Process owner(sweep_args(sweep, {"--workers", "1"}), dir_ / "out", dir_ / "err");
    ASSERT_TRUE(wait_until([&] {
      return fs::exists(db_) && Store(db_).queue().counts(1).succeeded >= 1;
    })) << read_text(dir_ / "err");
    owner.signal(SIGKILL);
    ASSERT_EQ(owner.wait(10s), 128 + SIGKILL);
  }
  const int stored_at_kill = Store(db_).queue().counts(1).succeeded;
  ASSERT_LT(stored_at_kill, 5) << "the owner was killed after the sweep ended";
  // The tasks go on without their owner: a result waits in the spool.
  ASSERT_TRUE(wait_until([&] {
    return fs::exists(spool_ / "results") && !fs::is_empty(spool_ / "results");
  })) << "no task finished while the owner was gone";
  const Finished f = granudamp(sweep_args(sweep, {"--workers", "1"}));
  ASSERT_EQ(f.exit_code, 0) << f.err;
  Store store(db_);
  const std::vector<JobRecord> jobs = store.queue().jobs(1);
  ASSERT_EQ(jobs.size(), 5u);
  for (const JobRecord& job : jobs) {
    EXPECT_EQ(job.status, JobStatus::succeeded) << job.error;
    EXPECT_EQ(job.attempts, 1) << "job " << job.job_id << " was submitted again";
  }
  EXPECT_EQ(query(db_, "SELECT count(*) FROM results")[0][0], "5");
  // The restarted owner submitted nothing: it followed the array it found in the store.
  EXPECT_NE(f.err.find("0 tasks in 0 arrays submitted"), std::string::npos) << f.err;
  const std::vector<std::string> tasks = recorded_tasks();
  std::set<std::string> arrays;
  for (const std::string& t : tasks) arrays.insert(t.substr(0, t.find('_')));
  EXPECT_EQ(arrays.size(), 1u);
}

TEST_F(SlurmBackend, CancelledSweepTakesItsTasksOutOfTheQueue) {
  // Jobs of 5 s simulated (over ten seconds each; all are cancelled): at 0.05 s, once the
  // engine stopped opening an OpenMP region per loop (docs/performance.md "Small beds"),
  // the first two tasks completed before the cancel reached them.
  const fs::path sweep = write_sweep(tiny_dem_sweep(5.0, {1.0, 2.0, 3.0, 4.0}));
  Process owner(sweep_args(sweep, {"--workers", "1", "--no-settle-sharing"}), dir_ / "out",
                dir_ / "err");
  std::vector<std::string> tasks;
  ASSERT_TRUE(wait_until([&] {
    tasks = recorded_tasks();
    return tasks.size() == 4 && state_of(tasks[0]) == "RUNNING";
  })) << read_text(dir_ / "err");
  // The running task's progress reaches the store (and so GET /v1/sweeps/1).
  EXPECT_TRUE(wait_until([&] {
    for (const JobRecord& job : Store(db_).queue().jobs(1)) {
      if (job.status == JobStatus::running && job.progress > 0 && job.progress < 1) return true;
    }
    return false;
  })) << read_text(dir_ / "err");
  Store(db_).queue().cancel_sweep(1);  // what DELETE /v1/sweeps/1 does
  EXPECT_EQ(owner.wait(60s), 1) << read_text(dir_ / "err");
  const std::string array = tasks[0].substr(0, tasks[0].find('_'));
  // squeue without --states=all: what is pending, running or completing.
  EXPECT_TRUE(
      wait_until([&] { return shell("squeue --noheader --array --jobs=" + array).empty(); }, 20s))
      << shell("squeue --array --jobs=" + array);
  // The running task was cancelled; the pending ones never started: squeue shows what is
  // left of them only as the array's record, "ARRAY|CANCELLED".
  EXPECT_EQ(state_of(tasks[0]), "CANCELLED");
  for (const std::string& t : tasks) {
    const std::string state = state_of(t);
    EXPECT_TRUE(state == "CANCELLED" || state.empty()) << t << ": " << state;
  }
  Store store(db_);
  EXPECT_EQ(store.queue().counts(1).cancelled, 4);
}

TEST_F(SlurmBackend, FailingTaskKeepsItsErrorAndLog) {
  const fs::path missing = dir_ / "no-such-packing.json";
  const fs::path sweep =
      write_sweep({{"name", "failing"},
                   {"scene", granudamp::testing::packing_file_scene(missing)},
                   // 230 Hz: the scene's 0.01 s holds its 2-cycle measurement window, so
                   // the sweep is queued and the task fails at run time, on the missing
                   // packing file (a window that does not fit is refused before queueing).
                   {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", {230}}}}}});
  const Finished f = granudamp(sweep_args(sweep));
  EXPECT_EQ(f.exit_code, 1) << f.err;
  Store store(db_);
  const std::optional<JobRecord> job = store.queue().job(1);
  ASSERT_TRUE(job);
  EXPECT_EQ(job->status, JobStatus::failed);
  EXPECT_EQ(job->attempts, 1) << "an engine error is not retried: it would fail the same way";
  EXPECT_NE(job->error.find(missing.string()), std::string::npos) << job->error;
  const std::vector<std::string> tasks = recorded_tasks();
  ASSERT_EQ(tasks.size(), 1u);
  EXPECT_EQ(state_of(tasks[0]), "FAILED");
  const fs::path log = spool_ / "logs" / (tasks[0] + ".log");
  EXPECT_NE(job->error.find(log.string()), std::string::npos) << job->error;
  ASSERT_TRUE(fs::exists(log));
  EXPECT_NE(read_text(log).find("job 1 failed"), std::string::npos) << read_text(log);
}

TEST_F(SlurmBackend, TaskLostOnItsLastAttemptFailsWithHowItEndedAndItsLog) {
  // Long enough (5 s simulated, over ten seconds) never to end before the scancel; it is
  // not run again.
  const fs::path sweep = write_sweep(tiny_dem_sweep(5.0, {2.0}));
  Process owner(sweep_args(sweep, {"--no-settle-sharing", "--max-attempts", "1"}), dir_ / "out",
                dir_ / "err");
  const std::string task = running_task();
  ASSERT_FALSE(task.empty()) << read_text(dir_ / "err");
  shell("scancel " + task);
  EXPECT_EQ(owner.wait(60s), 1) << read_text(dir_ / "err");
  const std::optional<JobRecord> job = Store(db_).queue().job(1);
  ASSERT_TRUE(job);
  EXPECT_EQ(job->status, JobStatus::failed);
  // The worker caught scancel's SIGTERM and wrote a checkpoint (a job that is run again
  // resumes from it): the task ended with no result but that.
  EXPECT_NE(job->error.find("Slurm task " + task +
                            " ended CANCELLED, stopped on a signal with its checkpoint at step "),
            std::string::npos)
      << job->error;
  EXPECT_NE(job->error.find(", after 1 attempts"), std::string::npos) << job->error;
  // The end of its log, where slurmstepd wrote why the task stopped.
  const std::size_t tail = job->error.find("--- end of its log ---");
  ASSERT_NE(tail, std::string::npos) << job->error;
  EXPECT_NE(job->error.find("CANCELLED AT", tail), std::string::npos) << job->error;
}

TEST_F(SlurmBackend, ServeRunsApiSubmittedSweepsAsSlurmTasks) {
  // --workers: tasks of one array at once, as for `granudamp sweep --scheduler slurm`.
  granudamp::testing::Server serve(
      dir_, db_, {"--scheduler", "slurm", "--spool", spool_.string(), "--poll-s", "0.2"}, 4);
  ASSERT_GT(serve.port(), 0) << serve.errors();
  httplib::Client client("127.0.0.1", serve.port());
  const httplib::Result created = client.Post(
      "/v1/sweeps", zero_granule_sweep("served", {80, 230, 315}).dump(), "application/json");
  ASSERT_TRUE(created);
  ASSERT_EQ(created->status, 201) << created->body;
  const std::int64_t id = json::parse(created->body)["id"];
  json state;
  ASSERT_TRUE(wait_until([&] {
    const httplib::Result r = client.Get("/v1/sweeps/" + std::to_string(id));
    if (!r || r->status != 200) return false;
    state = json::parse(r->body);
    return state["counts"]["succeeded"] == 3;
  })) << state.dump()
      << read_text(dir_ / "serve.err");
  serve.process().signal(SIGTERM);
  EXPECT_EQ(serve.process().wait(30s), 0) << serve.errors();
  EXPECT_EQ(recorded_tasks().size(), 3u) << "each job ran as a Slurm task";
  for (const JobRecord& job : Store(db_).queue().jobs(id)) EXPECT_EQ(job.worker, "slurm");
}

// The pid of the granudamp worker of a task of `spool` ("" none): the process whose
// command line names a manifest in the spool.
pid_t worker_pid(const fs::path& spool) {
  const std::string manifest_dir = (spool / "arrays").string();
  for (const fs::directory_entry& entry : fs::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmdline = read_text(entry.path() / "cmdline");
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.find(" worker --manifest " + manifest_dir) != std::string::npos)
      return static_cast<pid_t>(std::stol(name));
  }
  return 0;
}

// Whether `signal` is pending on the process `pid` (blocked or, the process stopped, not yet
// handled): /proc/PID/status's SigPnd (the thread's) or ShdPnd (the process's) has its bit.
bool signal_pending(pid_t pid, int signal) {
  std::istringstream status(read_text(fs::path("/proc") / std::to_string(pid) / "status"));
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("SigPnd:", 0) != 0 && line.rfind("ShdPnd:", 0) != 0) continue;
    const unsigned long long mask = std::stoull(line.substr(7), nullptr, 16);
    if ((mask >> (signal - 1)) & 1) return true;
  }
  return false;
}

class SlurmCheckpoints : public SlurmBackend {
 protected:
  void SetUp() override {
    SlurmBackend::SetUp();
    if (IsSkipped()) return;
    sweep_ =
        write_sweep(granudamp::testing::checkpointed_job_sweep(json::parse(read_text(kQuick))));
  }

  // The job run by a local worker, never interrupted (one thread, as the tasks run);
  // `settle_sharing`: its bed settled as a shared one (and kept in the reference store).
  void run_reference(bool settle_sharing = false) {
    const std::string db = (dir_ / "reference.sqlite").string();
    std::vector<std::string> args = {
        "sweep", sweep_.string(),           "--db", db, "--workers", "1", "--threads-per-job",
        "1",     "--checkpoint-interval-s", "1e6"};
    if (!settle_sharing) args.push_back("--no-settle-sharing");
    Process p(args, dir_ / "reference.out", dir_ / "reference.err");
    // Four minutes: seconds here, but a sanitizer build beside other builds once took two.
    ASSERT_EQ(p.wait(240s), 0) << read_text(dir_ / "reference.err");
    Store store(db);
    reference_ = json::parse(*store.results().result_json(1));
    reference_series_ = store.results().series(1);
    ASSERT_FALSE(reference_series_.empty());
  }

  // The step `text` says after `said`; -1 if it does not say it.
  static long step_after(const std::string& text, const std::string& said) {
    const std::size_t at = text.find(said);
    if (at == std::string::npos) return -1;
    return std::stol(text.substr(at + said.size()));
  }

  // The job succeeded on its second task, which resumed from `resumed_at_step` (logged
  // and in the result): the stored result equals the uninterrupted one in everything but
  // what measures the process (wall times, the rate, the step it resumed at), its series
  // bit for bit, and nothing of its checkpoints is left in the store or the spool.
  void expect_reference_result(long resumed_at_step) {
    Store store(db_);
    const std::optional<JobRecord> job = store.queue().job(1);
    ASSERT_TRUE(job);
    ASSERT_EQ(job->status, JobStatus::succeeded) << job->error;
    EXPECT_EQ(job->attempts, 2) << "the stopped task, then the one that resumed";
    // The steps are the whole job's, as the uninterrupted run counts them (the same result
    // below), the second task having run only those after the checkpoint.
    granudamp::testing::expect_resumed_to_reference(store, resumed_at_step, reference_,
                                                    reference_series_);
    EXPECT_TRUE(fs::is_empty(spool_ / "checkpoints"));
  }

  // Sends the warning signal to `task`, whose worker the test paused (SIGSTOP): a pause
  // at a chosen point, not a sleep, makes the signal come where the test wants whatever the
  // machine's load (the tasks run at another priority than the test's processes). Slurm
  // continues a paused task as it signals it (seen here: the worker ends without a SIGCONT
  // of the test's); should the signal be left pending instead, it is continued here. True
  // once the worker has ended or has the signal.
  bool signal_paused(pid_t worker, const std::string& task) {
    if (shell("scancel --signal=USR1 --batch " + task) != "") return false;
    return continued_once_signalled(worker);
  }

  // Waits (90 s at most) until the paused worker has ended or has SIGUSR1 pending, then
  // continues it; false if neither came.
  bool continued_once_signalled(pid_t worker) {
    const fs::path alive = fs::path("/proc") / std::to_string(worker);
    const bool signalled =
        wait_until([&] { return !fs::exists(alive) || signal_pending(worker, SIGUSR1); }, 90s);
    kill(worker, SIGCONT);
    return signalled;
  }

  // The owner of the one job, which settles its own bed, with no checkpoint due by time
  // (the interval is longer than the job).
  Process start_owner() {
    return Process(sweep_args(sweep_, {"--no-settle-sharing", "--checkpoint-interval-s", "1e6"}),
                   dir_ / "out", dir_ / "err");
  }

  // The worker that has paused itself right after one of its checkpoints past step 0, as
  // GRANUDAMP_WORKER_PAUSE_FILE=`pause_file` in the owner's environment asks
  // (app/worker_command.cpp): its pid and that checkpoint's step and phase once the file
  // names a stopped process, or {0, -1, ""} if none paused within two minutes.
  struct Paused {
    pid_t worker = 0;
    long step = -1;
    std::string phase;
  };
  Paused paused_worker(const fs::path& pause_file) {
    Paused paused;
    wait_until(
        [&] {
          std::istringstream said(read_text(pause_file));
          long pid = 0;
          return said >> pid >> paused.step >> paused.phase &&
                 stopped(paused.worker = static_cast<pid_t>(pid));
        },
        120s);
    return paused;
  }

  // Whether the process `pid` is stopped (SIGSTOP): /proc/PID/stat's state is T.
  static bool stopped(pid_t pid) {
    const std::string stat = read_text(fs::path("/proc") / std::to_string(pid) / "stat");
    const std::size_t name_end = stat.rfind(')');
    return name_end != std::string::npos && stat.compare(name_end, 3, ") T") == 0;
  }

  // The checkpoint a task wrote on the warning signal (its worker paused as it begins, then
  // signalled: signal_paused), damaged in the spool by `damage` before the owner reads it
  // (the owner is paused with SIGSTOP from before the signal until the damage is done; no
  // checkpoint falls due by time):
  // its checksum catches it when the owner collects it, the owner drops it with a line
  // naming the file, and the job, submitted again, runs from its start to the
  // uninterrupted result.
  void expect_damaged_checkpoint_dropped(void (*damage)(std::string& blob)) {
    run_reference();
    Process owner = start_owner();
    const std::string first = running_task();
    ASSERT_FALSE(first.empty()) << read_text(dir_ / "err");
    const pid_t worker = worker_pid(spool_);
    ASSERT_GT(worker, 0);
    ASSERT_EQ(kill(worker, SIGSTOP), 0);
    owner.signal(SIGSTOP);
    ASSERT_TRUE(signal_paused(worker, first));
    // The worker writes its checkpoint, then its result file, then ends.
    const fs::path checkpoint = spool_ / "checkpoints" / "job-1.checkpoint";
    const bool stopped = wait_until([&] { return fs::exists(spool_ / "results" / "job-1.json"); });
    std::string blob = read_text(checkpoint);
    if (stopped && !blob.empty()) {
      damage(blob);
      std::ofstream(checkpoint, std::ios::binary | std::ios::trunc) << blob;
    }
    owner.signal(SIGCONT);
    ASSERT_TRUE(stopped) << "the task did not stop";
    ASSERT_FALSE(blob.empty()) << "the task stopped without a checkpoint";
    ASSERT_EQ(owner.wait(120s), 0) << read_text(dir_ / "err");
    const std::string err = read_text(dir_ / "err");
    EXPECT_NE(err.find("granudamp: job 1: the checkpoint " + checkpoint.string() +
                       " is not kept: the checkpoint fails its checksum"),
              std::string::npos)
        << err;
    EXPECT_FALSE(Store(db_).checkpoints().find(1));
    expect_reference_result(0);
  }

  fs::path sweep_;
  json reference_;
  std::vector<double> reference_series_;
};

// What a preemption's warning sends (sbatch --signal=B:USR1@S, --warning-signal-s), sent
// here at once with scancel --signal=USR1 --batch to a worker that has paused itself in
// the excitation right after one of its periodic checkpoints (every 0.05 s of wall time)
// past step 0 (GRANUDAMP_WORKER_PAUSE_FILE): the signal comes at a step the worker has
// reached and before its end whatever the machine's load (a signal sent after a share of
// the reference's wall time once came after the task's end under load). On the signal it
// writes one more checkpoint, at that step or later, and the second task resumes from it.
TEST_F(SlurmCheckpoints,
       TaskStoppedByTheWarningSignalResumesFromItsCheckpointToTheUninterruptedResult) {
  run_reference();
  const fs::path pause_file = dir_ / "paused";
  setenv("GRANUDAMP_WORKER_PAUSE_FILE", pause_file.c_str(), 1);
  setenv("GRANUDAMP_WORKER_PAUSE_PHASE", "excite", 1);
  Process owner(sweep_args(sweep_, {"--no-settle-sharing", "--checkpoint-interval-s", "0.05"}),
                dir_ / "out", dir_ / "err");
  unsetenv("GRANUDAMP_WORKER_PAUSE_FILE");
  unsetenv("GRANUDAMP_WORKER_PAUSE_PHASE");
  const std::string first = running_task();
  ASSERT_FALSE(first.empty()) << read_text(dir_ / "err");
  const Paused paused = paused_worker(pause_file);
  ASSERT_GT(paused.step, 0) << "no worker paused: " << read_text(dir_ / "err");
  EXPECT_EQ(paused.phase, "excite");
  EXPECT_EQ(paused.worker, worker_pid(spool_)) << "the paused worker is the task's";
  ASSERT_TRUE(signal_paused(paused.worker, first)) << read_text(dir_ / "err");
  ASSERT_EQ(owner.wait(120s), 0) << read_text(dir_ / "err");
  // The task said it stopped on the signal with a checkpoint (its log is kept), the owner
  // that it submits it again, and the next task resumed from that step.
  const std::string first_log = read_text(spool_ / "logs" / (first + ".log"));
  const long step = step_after(first_log, "job 1 stopped on signal " + std::to_string(SIGUSR1) +
                                              " with its checkpoint at step ");
  ASSERT_GE(step, paused.step) << first_log;
  EXPECT_NE(first_log.find("paused after its checkpoint at step " +
                           std::to_string(paused.step) + " (excite)"),
            std::string::npos)
      << first_log;
  const std::string err = read_text(dir_ / "err");
  EXPECT_NE(err.find("job 1: Slurm task " + first + " ended "), std::string::npos) << err;
  EXPECT_NE(
      err.find(", stopped on a signal with its checkpoint at step " + std::to_string(step) + "\n"),
      std::string::npos)
      << err;
  const std::vector<std::string> tasks = recorded_tasks();
  ASSERT_EQ(tasks.size(), 1u);
  EXPECT_NE(tasks[0], first) << "the job's row names the task that resumed it";
  RecordProperty("paused_step", static_cast<int>(paused.step));
  RecordProperty("checkpoint_step", static_cast<int>(step));
  expect_reference_result(step);
}

// Slurm's shortest time limit is a minute (--time counts whole minutes) and slurmctld
// looks for tasks past theirs about every 30 s; a job of seconds outlasts it only if it
// waits, so the test pauses the worker (SIGSTOP, no CPU) once the owner has stored one of
// its periodic checkpoints. At the limit Slurm sends SIGCONT and SIGTERM and, KillWait
// (2 s) later, SIGKILL: the worker, continued, writes its checkpoint on the SIGTERM and
// stops, and the second task resumes from that one (after the one seen here).
TEST_F(SlurmCheckpoints, TaskKilledByItsTimeLimitResumesFromItsCheckpointToTheUninterruptedResult) {
  Process owner(sweep_args(sweep_, {"--no-settle-sharing", "--checkpoint-interval-s", "0.2",
                                    "--time-limit", "1"}),
                dir_ / "out", dir_ / "err");
  const std::string first = running_task();
  ASSERT_FALSE(first.empty()) << read_text(dir_ / "err");
  std::optional<granudamp::results::StoredCheckpoint> seen;
  ASSERT_TRUE(wait_until([&] {
    seen = Store(db_).checkpoints().find(1);
    return seen && seen->step > 0;
  })) << read_text(dir_ / "err");
  const pid_t worker = worker_pid(spool_);
  ASSERT_GT(worker, 0);
  ASSERT_EQ(kill(worker, SIGSTOP), 0);
  EXPECT_EQ(seen->worker, "slurm") << "the owner stored it, the store's one writer";
  run_reference();  // meanwhile
  ASSERT_EQ(owner.wait(180s), 0) << read_text(dir_ / "err");
  EXPECT_EQ(state_of(first), "TIMEOUT");
  const std::vector<std::string> tasks = recorded_tasks();
  ASSERT_EQ(tasks.size(), 1u);
  ASSERT_NE(tasks[0], first);
  // The second task's log went with its success; the result says where it began.
  const std::optional<std::string> result = Store(db_).results().result_json(1);
  ASSERT_TRUE(result) << read_text(dir_ / "err");
  const long step = json::parse(*result).value("resumed_at_step", -1L);
  EXPECT_GE(step, seen->step) << "resumed from before the checkpoint the owner had stored";
  // The limit's SIGCONT and SIGTERM reached the paused worker, which checkpointed there.
  const std::string first_log = read_text(spool_ / "logs" / (first + ".log"));
  EXPECT_NE(first_log.find("DUE TO TIME LIMIT"), std::string::npos) << first_log;
  EXPECT_EQ(step_after(first_log, "job 1 stopped on signal " + std::to_string(SIGTERM) +
                                      " with its checkpoint at step "),
            step)
      << first_log;
  RecordProperty("checkpoint_step", static_cast<int>(step));
  expect_reference_result(step);
}

// A settle task, which settles the bed that the jobs with its settle key share, stopped by
// the warning signal (scancel --signal=USR1 --batch) past a third of its settling: once
// the owner has stored one of its periodic checkpoints there, its worker is paused and
// signalled (signal_paused). Its checkpoints are the settling job's; the owner stores
// them, and the settle task submitted again resumes from the one written on the signal:
// the bed it writes is the uninterrupted one bit for bit (all but its wall time), and so is
// the job's result. Settling here lasts 0.2 s simulated (2-5 s of wall time).
TEST_F(SlurmCheckpoints, SettleTaskStoppedByTheWarningSignalResumesToTheUninterruptedBed) {
  json description = granudamp::testing::checkpointed_job_sweep(json::parse(read_text(kQuick)));
  description["set"]["numerics.settle_max_s"] = 0.2;
  sweep_ = write_sweep(description);
  run_reference(true);
  const std::string reference_db = (dir_ / "reference.sqlite").string();
  const auto reference_bed = query(reference_db, "SELECT settle_key FROM settled_beds");
  ASSERT_EQ(reference_bed.size(), 1u);
  const std::string key = reference_bed[0][0];
  const long settle_steps = reference_.at("settle").at("steps").get<long>();

  Process owner(sweep_args(sweep_, {"--checkpoint-interval-s", "0.2"}), dir_ / "out", dir_ / "err");
  // Well into settling (the bed has landed by a third of it): once the owner has stored a
  // checkpoint of it past a third of its steps.
  std::optional<granudamp::results::StoredCheckpoint> seen;
  ASSERT_TRUE(wait_until([&] {
    seen = Store(db_).checkpoints().find(1);
    return seen && seen->phase == "settle" && seen->step > settle_steps / 3;
  })) << read_text(dir_ / "err");
  const pid_t worker = worker_pid(spool_);
  ASSERT_GT(worker, 0);
  ASSERT_EQ(kill(worker, SIGSTOP), 0);
  const auto rows_before = query(db_, "SELECT settle_task FROM slurm_tasks WHERE job_id = 1");
  ASSERT_EQ(rows_before.size(), 1u);
  const std::string first = rows_before[0][0];
  ASSERT_TRUE(signal_paused(worker, first)) << read_text(dir_ / "err");
  ASSERT_EQ(owner.wait(120s), 0) << read_text(dir_ / "err");

  // The first settle task stopped with its checkpoint in the middle of settling; the
  // owner said so and submitted the job (whose task waited for the bed) again.
  const std::string first_log = read_text(spool_ / "logs" / (first + ".log"));
  const long step =
      step_after(first_log, "settling the bed of job 1 stopped on signal " +
                                std::to_string(SIGUSR1) + " with its checkpoint at step ");
  ASSERT_GE(step, seen->step) << first_log;
  EXPECT_LT(step, settle_steps) << "the signal came after settling";
  RecordProperty("checkpoint_step", static_cast<int>(step));
  const std::string err = read_text(dir_ / "err");
  EXPECT_NE(err.find("granudamp: the bed " + key + ": settle task " + first + " ended "),
            std::string::npos)
      << err;
  EXPECT_NE(
      err.find(", stopped on a signal with its checkpoint at step " + std::to_string(step) + "\n"),
      std::string::npos)
      << err;
  // The settle task submitted again began at that step: it did not settle the steps
  // before it again (its result file and its log say so).
  const auto rows = query(db_, "SELECT settle_task FROM slurm_tasks WHERE job_id = 1");
  ASSERT_EQ(rows.size(), 1u);
  const std::string second = rows[0][0];
  ASSERT_NE(second, first);
  EXPECT_EQ(state_of(second), "COMPLETED");
  const json settled = json::parse(read_text(spool_ / "results" / ("settle-" + key + ".json")));
  EXPECT_EQ(settled.value("resumed_at_step", -1L), step) << settled.dump();
  const std::string second_log = read_text(spool_ / "logs" / (second + ".log"));
  EXPECT_NE(second_log.find("job 1: resuming from its checkpoint at step " + std::to_string(step) +
                            " (settle)"),
            std::string::npos)
      << second_log;

  // The bed, bit for bit the uninterrupted one but for the wall time it took (its
  // doubles are written bit for bit: equal bytes, equal bits).
  const auto bed_blob = [](const std::string& db, const std::string& settle_key) {
    std::string blob;
    sqlite3* handle = nullptr;
    if (sqlite3_open_v2(db.c_str(), &handle, SQLITE_OPEN_READONLY, nullptr) == SQLITE_OK) {
      sqlite3_stmt* row = nullptr;
      sqlite3_prepare_v2(handle, "SELECT blob FROM settled_beds WHERE settle_key = ?1", -1, &row,
                         nullptr);
      sqlite3_bind_text(row, 1, settle_key.c_str(), -1, SQLITE_TRANSIENT);
      if (sqlite3_step(row) == SQLITE_ROW) {
        blob.assign(static_cast<const char*>(sqlite3_column_blob(row, 0)),
                    static_cast<std::size_t>(sqlite3_column_bytes(row, 0)));
      }
      sqlite3_finalize(row);
    }
    sqlite3_close(handle);
    granudamp::SettledBed bed = granudamp::sweeper::decode_settled_bed(blob);
    bed.wall_time_s = 0;
    return granudamp::sweeper::encode_settled_bed(bed);
  };
  const std::string bed = bed_blob(db_, key);
  EXPECT_EQ(bed, bed_blob(reference_db, key));
  EXPECT_EQ(granudamp::sweeper::decode_settled_bed(bed).steps, settle_steps);
  // The job's result (its task took the resumed bed from the spool, resuming nothing).
  expect_reference_result(0);
}

// The warning as sbatch itself sends it: --warning-signal-s 55 with the one-minute
// --time-limit (Slurm's shortest) asks for SIGUSR1 5 s into the task, which Slurm sends
// when it next looks for tasks near their limit (about every 30 s). A job of seconds would
// be over by then, so its worker is paused (SIGSTOP, no CPU) as it begins: the signal it
// handles is the one Slurm sent. It checkpoints and stops, the task ends FAILED by its
// exit code (128 + 10), not by its limit, and the next task resumes from that step to the
// uninterrupted result.
TEST_F(SlurmCheckpoints, TaskWarnedBySbatchAheadOfItsTimeLimitResumesFromItsCheckpoint) {
  Process owner(sweep_args(sweep_, {"--no-settle-sharing", "--checkpoint-interval-s", "1e6",
                                    "--time-limit", "1", "--warning-signal-s", "55"}),
                dir_ / "out", dir_ / "err");
  const std::string first = running_task();
  ASSERT_FALSE(first.empty()) << read_text(dir_ / "err");
  const pid_t worker = worker_pid(spool_);
  ASSERT_GT(worker, 0);
  ASSERT_EQ(kill(worker, SIGSTOP), 0);
  const bool warned = continued_once_signalled(worker);
  ASSERT_TRUE(warned) << "no SIGUSR1 from Slurm within 90 s";
  run_reference();  // meanwhile
  ASSERT_EQ(owner.wait(120s), 0) << read_text(dir_ / "err");
  EXPECT_EQ(state_of(first), "FAILED");
  const std::string first_log = read_text(spool_ / "logs" / (first + ".log"));
  const long step = step_after(first_log, "job 1 stopped on signal " + std::to_string(SIGUSR1) +
                                              " with its checkpoint at step ");
  ASSERT_GT(step, 0) << first_log;
  EXPECT_EQ(first_log.find("DUE TO TIME LIMIT"), std::string::npos) << first_log;
  RecordProperty("checkpoint_step", static_cast<int>(step));
  expect_reference_result(step);
}

TEST_F(SlurmCheckpoints, ACheckpointWithAChangedByteInTheSpoolIsDroppedAndTheJobRunsFromItsStart) {
  expect_damaged_checkpoint_dropped([](std::string& blob) {
    blob[blob.size() / 2] = static_cast<char>(blob[blob.size() / 2] ^ 0x10);
  });
}

TEST_F(SlurmCheckpoints, ATruncatedCheckpointInTheSpoolIsDroppedAndTheJobRunsFromItsStart) {
  expect_damaged_checkpoint_dropped([](std::string& blob) { blob.resize(blob.size() / 2); });
}

TEST_F(SlurmBackend, WrongSlurmSettingIsRefusedNamingTheOption) {
  const fs::path sweep = write_sweep(zero_granule_sweep("refused", {80}));
  const Finished f = granudamp(sweep_args(sweep, {"--time-limit", "soon"}));
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("--time-limit \"soon\""), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("HH:MM:SS"), std::string::npos) << f.err;
}

}  // namespace
