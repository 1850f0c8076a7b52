// Design optimisation (sweeper/optimise/optimisation.hpp, `granudamp optimise`): the closed-form
// bare link's resonant mass found by every accepted algorithm, constraints moving the
// optimum to their edge, the stored history, a rerun replayed from the store without
// running the engine, cancelling and resuming, and bad descriptions refused by the real
// process before anything is stored.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "results/store.hpp"
#include "sweeper/scheduling/job_runner.hpp"
#include "sweeper/optimise/optimisation.hpp"
#include "sweeper/scheduling/scheduler.hpp"
#include "sweeper/sweeps/settled_beds.hpp"
#include "description_fixtures.hpp"
#include "temp_dir_fixture.hpp"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using granudamp::results::Store;
namespace sweeper = granudamp::sweeper;

const fs::path kQuick = fs::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes" / "quick.json";

// The default link (docs/model.md, Table 1): k = 3.76e7 N/m. Its transmissibility at 230 Hz,
// |k + i c w| / |k - m w^2 + i c w|, is largest where k - m w^2 = 0: m = k / w^2.
constexpr double kLinkStiffness_N_per_m = 3.76e7;
const double kOmega_rad_s = 2 * std::numbers::pi * 230.0;
const double kResonantMass_kg = kLinkStiffness_N_per_m / (kOmega_rad_s * kOmega_rad_s);

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// A damper with no granules: every evaluation is the closed form (about 0.3 ms).
json bare_link_optimisation(const std::string& algorithm, int budget) {
  return {{"name", "bare link " + algorithm},
          {"scene",
           {{"kind", "damper"},
            {"excitation", {{"frequency_Hz", 230}, {"acceleration_m_s2", 1.0}}},
            {"granules", {{"count", 0}, {"restitution", 0.5}}}}},
          {"variables", {{{"path", "link.mass_kg"}, {"lower", 5}, {"upper", 50}}}},
          {"objective", {{"quantity", "bare_transmissibility_dB"}, {"goal", "maximise"}}},
          {"algorithm", algorithm},
          {"max_evaluations", budget},
          {"xtol_rel", 1e-6}};
}

// Runs a sweep's jobs one after the other in the calling thread: the least a runner does,
// without the pool's start-up and polling (about 50 ms a sweep), for the closed form.
sweeper::RunEnd run_in_this_thread(const std::string& db, std::int64_t sweep_id,
                                   const std::atomic<bool>& stop) {
  Store store(db);
  sweeper::SettledBedCache beds;
  while (!stop.load()) {
    const auto job = store.queue().claim_job("test", 30, sweep_id);
    if (!job) return sweeper::RunEnd::finished;
    try {
      store.queue().finish_job(job->job_id, "test", sweeper::run_job(*job, store, beds, {}));
    } catch (const std::exception& e) {
      store.queue().fail_job(job->job_id, "test", e.what());
    }
  }
  return sweeper::RunEnd::stopped;
}

// The pool the command line uses.
sweeper::SweepRunner local_pool(const std::string& db, int workers) {
  return [db, workers](std::int64_t sweep_id, const std::atomic<bool>& stop) {
    sweeper::RunSettings settings;
    settings.workers = workers;
    settings.stop = &stop;
    return sweeper::LocalScheduler().run(db, sweep_id, settings, {});
  };
}

// A tiny DEM damper: four 6 mm granules of the quick scene, very short runs (about 0.5 s
// a job), two variables.
json tiny_dem_optimisation(const std::string& name, const std::string& algorithm, double duration_s,
                           int budget) {
  return {{"name", name},
          {"scene", kQuick.string()},
          {"set", granudamp::testing::tiny_dem_set(duration_s)},
          {"variables",
           {{{"path", "granules.friction_wall"}, {"lower", 0.1}, {"upper", 0.6}},
            {{"path", "excitation.acceleration_m_s2"},
             {"lower", 0.5},
             {"upper", 4},
             {"scale", "log"}}}},
          {"objective", {{"quantity", "damping_effect_dB"}, {"goal", "maximise"}}},
          {"algorithm", algorithm},
          {"max_evaluations", budget}};
}

class OptimiseTest : public granudamp::testing::TempDirTest {
 protected:
  OptimiseTest() : TempDirTest("granudamp_optimise_", "results.sqlite") {}

  // Queues and runs `description` in this process; returns the stored document.
  json optimise(const json& description,
                sweeper::OptimisationEnd expected_end = sweeper::OptimisationEnd::succeeded) {
    const sweeper::Optimisation opt = sweeper::parse_optimisation(description.dump(), dir_);
    Store store(db_);
    const std::int64_t id = sweeper::queue_optimisation(store, opt);
    const std::string db = db_;
    const sweeper::SweepRunner runner = [db](std::int64_t sweep_id, const std::atomic<bool>& stop) {
      return run_in_this_thread(db, sweep_id, stop);
    };
    EXPECT_EQ(sweeper::run_optimisation(db_, id, runner, nullptr), expected_end);
    return json::parse(sweeper::optimisation_json(store, id));
  }

  fs::path write(const json& description, const std::string& file = "opt.json") {
    const fs::path path = dir_ / file;
    std::ofstream(path) << description.dump(2);
    return path;
  }

  struct Finished {
    int exit_code = -1;
    std::string out, err;
  };
  // `granudamp ARGS...` as a process; `running` is called every 20 ms while it runs.
  Finished granudamp(const std::vector<std::string>& args,
                     const std::function<void(pid_t)>& running = {},
                     std::chrono::seconds timeout = 300s) {
    std::vector<std::string> argv_text = {GRANUDAMP_BINARY};
    argv_text.insert(argv_text.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : argv_text) argv.push_back(a.data());
    argv.push_back(nullptr);
    const fs::path out = dir_ / "out", err = dir_ / "err";
    posix_spawn_file_actions_t files;
    posix_spawn_file_actions_init(&files);
    posix_spawn_file_actions_addopen(&files, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_addopen(&files, 2, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_t pid = -1;
    const int rc = posix_spawn(&pid, argv[0], &files, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&files);
    Finished f;
    if (rc != 0) return f;
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      int status = 0;
      if (waitpid(pid, &status, WNOHANG) == pid) {
        f.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        break;
      }
      if (running) running(pid);
      std::this_thread::sleep_for(20ms);
    }
    if (f.exit_code == -1) {
      kill(pid, SIGKILL);
      waitpid(pid, nullptr, 0);
    }
    f.out = read_text(out);
    f.err = read_text(err);
    return f;
  }
};

// ---------------------------------------------------------------------------------------
// (a) The closed-form bare link: every accepted algorithm finds m = k / w^2.

class EveryAlgorithm : public OptimiseTest, public ::testing::WithParamInterface<std::string> {};

// Budgets from the evaluations each needed in a trial run (tolerance 0.1 kg reached
// after: DIRECT 11-12, CRS2 24, ISRES 292 with seed 1, local ones 7-15, default 44), with
// margin. DIRECT and ISRES stop only at the budget.
int budget_for(const std::string& algorithm) {
  if (algorithm == "GN_ISRES") return 600;
  if (algorithm == "GN_CRS2_LM") return 200;
  if (algorithm.starts_with("GN_")) return 60;
  return 100;
}

TEST_P(EveryAlgorithm, MaximisingTheBareTransmissibilityFindsTheResonantMass) {
  const std::string algorithm = GetParam();
  const json doc = optimise(bare_link_optimisation(algorithm, budget_for(algorithm)));
  ASSERT_FALSE(doc["best"].is_null()) << doc.dump();
  // 18.0041 kg for k = 3.76e7 N/m at 230 Hz; the issue asks for 0.1 kg.
  EXPECT_NEAR(kResonantMass_kg, 18.0041, 1e-4);
  EXPECT_NEAR(doc["best"]["design"]["link.mass_kg"].get<double>(), kResonantMass_kg, 0.1)
      << algorithm;
  EXPECT_LE(doc["evaluations"].get<int>(), budget_for(algorithm)) << "the budget holds";
  EXPECT_EQ(doc["status"], "succeeded");
  EXPECT_EQ(doc["algorithm"], algorithm);
}

std::vector<std::string> every_algorithm() {
  std::vector<std::string> names = {"default"};
  for (const std::string& name : sweeper::accepted_algorithms()) names.push_back(name);
  return names;
}

INSTANTIATE_TEST_SUITE_P(Optimise, EveryAlgorithm, ::testing::ValuesIn(every_algorithm()),
                         [](const auto& test) { return test.param; });

// ---------------------------------------------------------------------------------------
// (b) Constraints move the optimum to their edge.

TEST_F(OptimiseTest, AConstraintOnTheVariableExcludingTheOptimumMovesItToTheEdge) {
  for (const std::string algorithm : {"default", "LN_SBPLX", "GN_DIRECT_L"}) {
    json description = bare_link_optimisation(algorithm, 60);
    description["constraints"] = {{{"path", "link.mass_kg"}, {"max", 15}}};
    const json doc = optimise(description);
    ASSERT_FALSE(doc["best"].is_null()) << doc.dump();
    // T rises with m up to 18.0 kg, so the best below 15 kg is 15 kg; 0.1 kg as above.
    EXPECT_NEAR(doc["best"]["design"]["link.mass_kg"].get<double>(), 15.0, 0.1) << algorithm;
    for (const json& row : doc["history"]) {
      EXPECT_LE(row["design"]["link.mass_kg"].get<double>(), 15.0) << "the bound is a bound";
    }
  }
}

TEST_F(OptimiseTest, AConstraintOnAResultMovesTheOptimumToWhereItBinds) {
  // The link's amplitude is the excitation's times T; capping it at its value for 15 kg
  // excludes 15-21 kg (T is symmetric-ish about 18 kg), so the best feasible mass is 15 kg
  // or the matching point above the resonance, where T is the same: both are "at the
  // edge". The lower one is approached from the grid's best (cell centres of [5, 50]).
  const double zeta_c_Ns_per_m = 4.8e3;  // the default link damping (Table 1)
  const auto transmissibility = [&](double m_kg) {
    const double k = kLinkStiffness_N_per_m, w = kOmega_rad_s;
    return std::hypot(k, zeta_c_Ns_per_m * w) / std::hypot(k - m_kg * w * w, zeta_c_Ns_per_m * w);
  };
  const double excitation_amplitude_m = 1.0 / (kOmega_rad_s * kOmega_rad_s);
  const double cap_m = excitation_amplitude_m * transmissibility(15.0);
  for (const std::string algorithm : {"default", "LN_COBYLA", "LN_SBPLX"}) {
    json description = bare_link_optimisation(algorithm, 100);
    description["variables"][0]["upper"] = 18.0;  // below the resonance only
    description["variables"][0]["start"] = 6.0;
    description["constraints"] = {{{"path", "link_amplitude_m"}, {"max", cap_m}}};
    const json doc = optimise(description);
    ASSERT_FALSE(doc["best"].is_null()) << doc.dump();
    // 0.1 kg as above; the cap binds at 15 kg exactly (the closed form).
    EXPECT_NEAR(doc["best"]["design"]["link.mass_kg"].get<double>(), 15.0, 0.1) << algorithm;
    EXPECT_LE(doc["best"]["constraints"]["link_amplitude_m"].get<double>(), cap_m * (1 + 1e-6));
    bool some_infeasible = false;
    for (const json& row : doc["history"]) some_infeasible |= !row["feasible"].get<bool>();
    EXPECT_TRUE(some_infeasible) << "the cap excluded some evaluated designs";
  }
}

TEST_F(OptimiseTest, AConstraintOnADerivedSceneValueIsCheckedOnTheResult) {
  // The scene gives the acceleration; its displacement amplitude a / w^2 is derived, and
  // the result reports it (excitation_amplitude_m). The link's amplitude grows with the
  // excitation, so a cap on the excitation's amplitude binds: the best acceleration is
  // cap x w^2 = 2 m/s^2.
  const double cap_m = 2.0 / (kOmega_rad_s * kOmega_rad_s);
  json description = bare_link_optimisation("default", 40);
  description["variables"] = {
      {{"path", "excitation.acceleration_m_s2"}, {"lower", 0.5}, {"upper", 4}}};
  description["objective"] = {{"quantity", "link_amplitude_m"}, {"goal", "maximise"}};
  description["constraints"] = {{{"path", "excitation.amplitude_m"}, {"max", cap_m}}};
  const sweeper::Optimisation opt = sweeper::parse_optimisation(description.dump(), dir_);
  ASSERT_EQ(opt.constraints.size(), 1u);
  EXPECT_EQ(opt.constraints[0].quantity, "excitation_amplitude_m");
  const json doc = optimise(description);
  ASSERT_FALSE(doc["best"].is_null()) << doc.dump();
  // 0.5 % of the answer: COBYLA ends on the boundary to within its tolerances.
  EXPECT_NEAR(doc["best"]["design"]["excitation.acceleration_m_s2"].get<double>(), 2.0, 0.01);
  EXPECT_LE(doc["best"]["constraints"]["excitation_amplitude_m"].get<double>(), cap_m * (1 + 1e-6));
}

// No evaluation starts once max_wall_time_s has passed; the one running then ends. The
// limit is crossed by construction, not by the machine's speed: the base scene and the
// first two evaluations (closed forms, well under a second even under the sanitizers) run
// at once, the third sleeps past the 5 s limit, so exactly three evaluations are stored
// and no fourth starts. (It used to set 0.5 s against evaluations made to take 0.1 s and
// assert the run's wall time; under the sanitizers on a loaded machine the base scene
// alone took longer.)
TEST_F(OptimiseTest, TheWallTimeLimitEndsTheRunWithTheBestSoFar) {
  constexpr double kLimit_s = 5;
  json description = bare_link_optimisation("LN_SBPLX", 100);
  description["max_wall_time_s"] = kLimit_s;
  const sweeper::Optimisation opt = sweeper::parse_optimisation(description.dump(), dir_);
  Store store(db_);
  const std::int64_t id = sweeper::queue_optimisation(store, opt);
  const std::string db = db_;
  int sweeps = 0;
  const sweeper::SweepRunner slow = [db, &sweeps](std::int64_t sweep_id,
                                                  const std::atomic<bool>& stop) {
    // Sweep 1 is the base scene, sweep 4 the third evaluation.
    if (++sweeps == 4) std::this_thread::sleep_for(std::chrono::duration<double>(kLimit_s + 0.5));
    return run_in_this_thread(db, sweep_id, stop);
  };
  EXPECT_EQ(sweeper::run_optimisation(db_, id, slow, nullptr), sweeper::OptimisationEnd::succeeded);
  const json doc = json::parse(sweeper::optimisation_json(store, id));
  EXPECT_EQ(doc["evaluations"].get<int>(), 3) << "the one running at the limit ends; none starts";
  EXPECT_EQ(sweeps, 4);
  EXPECT_FALSE(doc["best"].is_null());
  EXPECT_EQ(doc["status"], "succeeded");
}

TEST_F(OptimiseTest, WithMoreVariablesThanTheBudgetGridsTheFirstPhaseIsALatinHypercube) {
  // Three variables and a budget of 10: a 2 x 2 x 2 grid is more than half the budget, so
  // the default lays out 5 points in which every variable takes each of 5 levels once.
  json description = bare_link_optimisation("default", 10);
  description["variables"] = {
      {{"path", "link.mass_kg"}, {"lower", 5}, {"upper", 50}},
      {{"path", "link.stiffness_N_per_m"}, {"lower", 1e7}, {"upper", 1e8}, {"scale", "log"}},
      {{"path", "link.damping_Ns_per_m"}, {"lower", 1e3}, {"upper", 1e4}}};
  const json doc = optimise(description);
  ASSERT_GE(doc["history"].size(), 5u);
  for (const char* path : {"link.mass_kg", "link.stiffness_N_per_m", "link.damping_Ns_per_m"}) {
    std::set<double> levels;
    for (std::size_t i = 0; i < 5; ++i)
      levels.insert(doc["history"][i]["design"][path].get<double>());
    EXPECT_EQ(levels.size(), 5u) << path;
  }
  // The grid's cell centres of [5, 50]: 9.5, 18.5, ..., 45.5 kg (12 digits).
  std::set<double> masses;
  for (std::size_t i = 0; i < 5; ++i)
    masses.insert(doc["history"][i]["design"]["link.mass_kg"].get<double>());
  EXPECT_EQ(masses, (std::set<double>{9.5, 18.5, 27.5, 36.5, 45.5}));
  EXPECT_EQ(doc["history"].size(), 10u) << "then the polish spends the rest";
}

TEST_F(OptimiseTest, ABandReducedByItsWorstCaseHasItsOptimumWhereTheEndsAgree) {
  // Maximise the lowest T over 220, 230 and 240 Hz: the ends are the lowest, and the best
  // mass is where T(m, 220 Hz) = T(m, 240 Hz), between their resonant masses k / w^2
  // (19.7 and 16.5 kg). Found here by bisection on the closed form (c = 4.8e3 N s/m, the
  // default link damping).
  const auto transmissibility = [](double m_kg, double f_Hz) {
    const double k = kLinkStiffness_N_per_m, c = 4.8e3, w = 2 * std::numbers::pi * f_Hz;
    return std::hypot(k, c * w) / std::hypot(k - m_kg * w * w, c * w);
  };
  double lo = 16.0, hi = 20.0;  // T(220) - T(240) < 0 at lo, > 0 at hi
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (transmissibility(mid, 220) < transmissibility(mid, 240) ? lo : hi) = mid;
  }
  json description = bare_link_optimisation("default", 60);
  description["objective"]["band"] = {{"start", 220}, {"stop", 240}, {"num", 3}};
  description["objective"]["reduce"] = "min";
  const json doc = optimise(description);
  ASSERT_FALSE(doc["best"].is_null()) << doc.dump();
  EXPECT_NEAR(doc["best"]["design"]["link.mass_kg"].get<double>(), lo, 0.1);
  // The objective is the band's minimum: 20 log10 T at the optimum, within the 0.1 kg.
  EXPECT_NEAR(doc["best"]["objective"].get<double>(), 20 * std::log10(transmissibility(lo, 220)),
              0.05);
  Store store(db_);
  const auto jobs = store.queue().jobs(doc["best"]["sweep_id"].get<std::int64_t>());
  EXPECT_EQ(jobs.size(), 3u) << "one job per band frequency";
}

TEST_F(OptimiseTest, TheObjectiveIsTheMeanOverTheRepeatsAndTheScatterTheirDeviation) {
  // Random packing: the seed changes the bed, so two repeats differ.
  json description = tiny_dem_optimisation("repeats", "LN_SBPLX", 0.02, 1);
  description["set"]["granules.packing"] = "random";
  description["repeats"] = 2;
  const json doc = optimise(description);
  ASSERT_EQ(doc["history"].size(), 1u);
  const json& row = doc["history"][0];
  Store store(db_);
  const auto jobs = store.queue().jobs(row["sweep_id"].get<std::int64_t>());
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(jobs[0].repeat, 0);
  EXPECT_EQ(jobs[1].repeat, 1);
  const double a = store.results().result_scalar(jobs[0].job_id, "damping_effect_dB").value();
  const double b = store.results().result_scalar(jobs[1].job_id, "damping_effect_dB").value();
  EXPECT_NE(a, b) << "the seeds gave different beds";
  // Mean and sample standard deviation of two values; rounding only.
  EXPECT_NEAR(row["objective"].get<double>(), 0.5 * (a + b), 1e-12);
  EXPECT_NEAR(row["scatter"].get<double>(), std::abs(a - b) / std::sqrt(2.0), 1e-12);
  // The same seeds at every design point: the base scene's jobs use seeds s and s + 1 too.
  const auto base_jobs = store.queue().jobs(doc["base"]["sweep_id"].get<std::int64_t>());
  ASSERT_EQ(base_jobs.size(), 2u);
  for (std::size_t r = 0; r < 2; ++r) {
    EXPECT_EQ(json::parse(base_jobs[r].scene_json)["numerics"]["seed"],
              json::parse(jobs[r].scene_json)["numerics"]["seed"]);
  }
}

// ---------------------------------------------------------------------------------------
// The stored history and reuse.

TEST_F(OptimiseTest, EveryEvaluationIsStoredAndTheNormalFormReadsBackTheSame) {
  const json description = bare_link_optimisation("LN_SBPLX", 30);
  const json doc = optimise(description);
  const sweeper::Optimisation opt = sweeper::parse_optimisation(description.dump(), dir_);
  const sweeper::Optimisation again = sweeper::parse_optimisation(opt.description_json, "/");
  EXPECT_EQ(again.description_json, opt.description_json);
  Store store(db_);
  const auto iterations = store.optimisations().iterations(doc["id"].get<std::int64_t>());
  ASSERT_EQ(iterations.size(), doc["history"].size());
  ASSERT_GT(iterations.size(), 3u);
  double best = -1e300;
  for (std::size_t i = 0; i < iterations.size(); ++i) {
    EXPECT_EQ(iterations[i].evaluation, static_cast<int>(i) + 1);
    ASSERT_TRUE(iterations[i].objective.has_value());
    best = std::max(best, *iterations[i].objective);
    // best_so_far is the running maximum, exactly (the same doubles).
    EXPECT_EQ(iterations[i].best_so_far.value_or(NAN), best);
    EXPECT_GT(iterations[i].sweep_id, 0);
  }
  EXPECT_EQ(doc["best"]["objective"].get<double>(), best);
  // The base scene (link.mass_kg = 18 kg, the default) is evaluated beside the history.
  EXPECT_EQ(doc["base"]["design"]["link.mass_kg"], 18.0);
  EXPECT_EQ(store.optimisations().optimisations_after(0, 10).size(), 1u);
  // A listing's row: the same figures without the history.
  const json row = json::parse(sweeper::optimisation_json(store, doc["id"], false));
  EXPECT_FALSE(row.contains("history"));
  EXPECT_EQ(row["evaluations"], doc["evaluations"]);
  EXPECT_EQ(row["best"], doc["best"]);
}

TEST_F(OptimiseTest, RunningTheSameOptimisationAgainAddsNothingAndANewNameReusesEveryJob) {
  const json first = optimise(bare_link_optimisation("LN_BOBYQA", 30));
  std::size_t jobs_before = 0;
  {
    Store store(db_);
    jobs_before = store.queue().jobs_after({}, 0, 100000).size();
  }
  const json again = optimise(bare_link_optimisation("LN_BOBYQA", 30));
  EXPECT_EQ(again["id"], first["id"]) << "the same name and description: the same optimisation";
  EXPECT_EQ(again["history"], first["history"]);
  Store store(db_);
  EXPECT_EQ(store.queue().jobs_after({}, 0, 100000).size(), jobs_before) << "nothing was queued";

  json renamed = bare_link_optimisation("LN_BOBYQA", 30);
  renamed["name"] = "renamed";
  const json replay = optimise(renamed);
  EXPECT_NE(replay["id"], first["id"]);
  EXPECT_EQ(replay["best"]["design"], first["best"]["design"]) << "the same deterministic path";
  ASSERT_EQ(replay["history"].size(), first["history"].size());
  for (const auto& job : store.queue().jobs_after({}, 0, 100000)) {
    if (job.job_id <= static_cast<std::int64_t>(jobs_before)) continue;
    EXPECT_TRUE(job.reused) << "job " << job.job_id << " ran the engine again";
  }
}

TEST_F(OptimiseTest, AServersPoolRunsTheEvaluationsWhileTheRunnerWaits) {
  // The HTTP server's arrangement: one pool for every sweep, waiting for work, and
  // optimisations whose runner only waits for their sweeps.
  std::atomic<bool> stop_pool{false};
  std::thread pool([&] {
    sweeper::RunSettings settings;
    settings.workers = 2;
    settings.wait_for_work = true;
    settings.stop = &stop_pool;
    sweeper::LocalScheduler().run(db_, 0, settings, {});
  });
  const sweeper::Optimisation opt =
      sweeper::parse_optimisation(bare_link_optimisation("LN_BOBYQA", 40).dump(), dir_);
  std::int64_t id = 0;
  {
    Store store(db_);
    id = sweeper::queue_optimisation(store, opt);
  }
  const sweeper::OptimisationEnd end =
      sweeper::run_optimisation(db_, id, sweeper::wait_for_pool(db_), nullptr);
  stop_pool = true;
  pool.join();
  EXPECT_EQ(end, sweeper::OptimisationEnd::succeeded);
  Store store(db_);
  const json doc = json::parse(sweeper::optimisation_json(store, id));
  // The tolerance of the closed-form tests above.
  EXPECT_NEAR(doc["best"]["design"]["link.mass_kg"].get<double>(), kResonantMass_kg, 0.1);
}

// ---------------------------------------------------------------------------------------
// (c) The tiny DEM damper: stored, replayed, stopped, killed, cancelled.

TEST_F(OptimiseTest, ATinyDamperIsOptimisedStoredAndReplayedWithoutRunningTheEngine) {
  const fs::path file = write(tiny_dem_optimisation("tiny", "default", 0.02, 4));
  const Finished run =
      granudamp({"optimise", file.string(), "--db", db_, "--workers", "2", "--format", "json"});
  ASSERT_EQ(run.exit_code, 0) << run.err;
  const json doc = json::parse(run.out);
  ASSERT_EQ(doc["history"].size(), 4u) << "the whole budget of 4 evaluations";
  ASSERT_FALSE(doc["best"].is_null());
  EXPECT_TRUE(doc["best"]["objective"].is_number());
  EXPECT_EQ(doc["best"]["scatter"], 0.0) << "one repeat";
  EXPECT_TRUE(doc["best"]["design"].contains("granules.friction_wall"));
  EXPECT_NE(run.err.find("4/4 evaluations"), std::string::npos) << run.err;
  std::int64_t last_job = 0;
  {
    Store store(db_);
    EXPECT_EQ(store.optimisations().iterations(doc["id"].get<std::int64_t>()).size(), 4u);
    int ran = 0;
    for (const auto& job : store.queue().jobs_after({}, 0, 1000)) {
      ran += job.reused ? 0 : 1;
      last_job = job.job_id;
    }
    EXPECT_GE(ran, 4) << "the first run ran the engine";
  }
  // The same optimisation under another name: every evaluation's jobs are reused.
  const fs::path renamed =
      write(tiny_dem_optimisation("tiny again", "default", 0.02, 4), "again.json");
  const Finished replay =
      granudamp({"optimise", renamed.string(), "--db", db_, "--format", "json"});
  ASSERT_EQ(replay.exit_code, 0) << replay.err;
  const json replayed = json::parse(replay.out);
  EXPECT_EQ(replayed["best"]["design"], doc["best"]["design"]);
  EXPECT_EQ(replayed["best"]["objective"], doc["best"]["objective"]);
  Store store(db_);
  int new_jobs = 0;
  for (const auto& job : store.queue().jobs_after({}, last_job, 1000)) {
    ++new_jobs;
    EXPECT_TRUE(job.reused) << "job " << job.job_id << " ran the engine";
    EXPECT_EQ(job.attempts, 0) << "no worker claimed job " << job.job_id;
  }
  EXPECT_GE(new_jobs, 4);
}

// Simulated seconds of an evaluation that a test must catch running.
constexpr double kSlowEnough_s = 0.3;

TEST_F(OptimiseTest, SigintStopsTheOptimisationAndTheSameCommandResumesIt) {
  // One evaluation at a time (LN_SBPLX), so that the stop falls between stored ones. Each
  // simulates 0.3 s, about 0.7 s of one core for its 4 granules; at 0.03 s (70 ms once the
  // engine stopped opening an OpenMP region per loop, docs/performance.md "Small beds")
  // all four ended between two of the test's polls.
  const fs::path file = write(tiny_dem_optimisation("resume", "LN_SBPLX", kSlowEnough_s, 4));
  bool signalled = false;
  Clock::time_point signalled_at;
  const Finished stopped =
      granudamp({"optimise", file.string(), "--db", db_, "--workers", "1"}, [&](pid_t pid) {
        if (signalled || !fs::exists(db_)) return;
        Store store(db_);
        const auto list = store.optimisations().optimisations_after(0, 1);
        if (list.empty() || store.optimisations().iterations(list[0].optimisation_id).size() < 2)
          return;
        kill(pid, SIGINT);
        signalled = true;
        signalled_at = Clock::now();
      });
  ASSERT_TRUE(signalled) << "the run ended before two evaluations were stored: " << stopped.err;
  EXPECT_EQ(stopped.exit_code, 130) << stopped.err;
  // The engine checks its cancel flag every few hundred steps; the run stops well within
  // a second (the bound).
  EXPECT_LT(Clock::now() - signalled_at, 1500ms);
  EXPECT_NE(stopped.err.find("Run the same command to resume"), std::string::npos) << stopped.err;
  std::size_t stored = 0;
  {
    Store store(db_);
    const auto record = store.optimisations().optimisation(1);
    ASSERT_TRUE(record);
    EXPECT_EQ(record->status, granudamp::results::JobStatus::queued) << "stopped, not cancelled";
    stored = store.optimisations().iterations(1).size();
    EXPECT_GE(stored, 2u);
    EXPECT_LT(stored, 4u);
  }
  const Finished resumed = granudamp({"optimise", file.string(), "--db", db_, "--format", "json"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.err.find(std::to_string(stored) + " already stored"), std::string::npos)
      << resumed.err;
  const json doc = json::parse(resumed.out);
  EXPECT_EQ(doc["history"].size(), 4u);
  EXPECT_EQ(doc["status"], "succeeded");
  // The stop changed nothing: the same description under another name (a fresh path,
  // every job reused from the store) evaluates the same designs in the same order.
  std::int64_t last_job = 0;
  {
    Store store(db_);
    for (const auto& job : store.queue().jobs_after({}, 0, 1000)) last_job = job.job_id;
  }
  const fs::path renamed = write(
      tiny_dem_optimisation("resume, uninterrupted", "LN_SBPLX", kSlowEnough_s, 4), "renamed.json");
  const Finished fresh = granudamp({"optimise", renamed.string(), "--db", db_, "--format", "json"});
  ASSERT_EQ(fresh.exit_code, 0) << fresh.err;
  const json uninterrupted = json::parse(fresh.out);
  ASSERT_EQ(uninterrupted["history"].size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(uninterrupted["history"][i]["design"], doc["history"][i]["design"]) << i;
    EXPECT_EQ(uninterrupted["history"][i]["objective"], doc["history"][i]["objective"]) << i;
  }
  Store store(db_);
  for (const auto& job : store.queue().jobs_after({}, last_job, 1000)) {
    EXPECT_TRUE(job.reused) << "job " << job.job_id;
  }
}

TEST_F(OptimiseTest, AKilledOptimisationRestartedWithTheSameCommandResumes) {
  // Slow enough to be caught between two stored evaluations (the SIGINT test above).
  const fs::path file = write(tiny_dem_optimisation("kill -9", "LN_SBPLX", kSlowEnough_s, 4));
  bool killed = false;
  const Finished first =
      granudamp({"optimise", file.string(), "--db", db_, "--workers", "1"}, [&](pid_t pid) {
        if (killed || !fs::exists(db_)) return;
        Store store(db_);
        const auto list = store.optimisations().optimisations_after(0, 1);
        if (list.empty() || store.optimisations().iterations(list[0].optimisation_id).size() < 2)
          return;
        kill(pid, SIGKILL);
        killed = true;
      });
  ASSERT_TRUE(killed) << first.err;
  EXPECT_EQ(first.exit_code, 128 + SIGKILL);
  std::size_t stored = 0;
  {
    Store store(db_);
    EXPECT_EQ(store.optimisations().optimisation(1)->status, granudamp::results::JobStatus::running)
        << "nobody could say otherwise";
    stored = store.optimisations().iterations(1).size();
  }
  const Finished resumed = granudamp({"optimise", file.string(), "--db", db_, "--format", "json"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  EXPECT_NE(resumed.err.find(std::to_string(stored) + " already stored"), std::string::npos)
      << resumed.err;
  const json doc = json::parse(resumed.out);
  EXPECT_EQ(doc["history"].size(), 4u);
  EXPECT_EQ(doc["status"], "succeeded");
  Store store(db_);
  for (const auto& job : store.queue().jobs_after({}, 0, 1000)) {
    EXPECT_EQ(job.status, granudamp::results::JobStatus::succeeded)
        << "job " << job.job_id << ": the killed process's job was requeued and ran";
  }
}

// The same with a fidelity ladder (docs/optimise.md "Noise and fidelity"): killed while
// the designs promoted from the short rung run at the long one, the same command resumes
// and ends with the history of a run that was never killed, value for value (the engine
// is deterministic on one thread per job).
TEST_F(OptimiseTest, AKilledMultiFidelityOptimisationResumesToTheUninterruptedHistory) {
  json description = tiny_dem_optimisation("kill -9, two fidelities", "default", kSlowEnough_s, 6);
  description["fidelities"] = json::array(
      {{{"name", "short"}, {"set", {{"numerics.duration_s", kSlowEnough_s / 2}}}},
       {{"name", "long"}, {"set", {{"numerics.duration_s", kSlowEnough_s}}}}});
  const fs::path file = write(description);
  const std::string reference_db = (dir_ / "reference.sqlite").string();
  const Finished reference = granudamp(
      {"optimise", file.string(), "--db", reference_db, "--workers", "1", "--format", "json"});
  ASSERT_EQ(reference.exit_code, 0) << reference.err;
  const json whole = json::parse(reference.out);
  ASSERT_GT(whole["history"].size(), 3u) << "the grid and at least one promoted design";

  bool killed = false;
  std::size_t stored_at_kill = 0;
  const Finished first =
      granudamp({"optimise", file.string(), "--db", db_, "--workers", "1"}, [&](pid_t pid) {
        if (killed || !fs::exists(db_)) return;
        Store store(db_);
        const auto list = store.optimisations().optimisations_after(0, 1);
        if (list.empty()) return;
        // The grid's evaluations are stored together when its sweep ends: kill after that,
        // while a promoted design's job runs.
        const auto stored = store.optimisations().iterations(list[0].optimisation_id);
        if (stored.empty()) return;
        bool running = false;
        for (const auto& job : store.queue().jobs_after({}, 0, 1000)) {
          running = running || job.status == granudamp::results::JobStatus::running;
        }
        if (!running) return;
        kill(pid, SIGKILL);
        killed = true;
        stored_at_kill = stored.size();
      });
  ASSERT_TRUE(killed) << first.err;
  EXPECT_EQ(first.exit_code, 128 + SIGKILL);
  EXPECT_LT(stored_at_kill, whole["history"].size());
  const Finished resumed = granudamp({"optimise", file.string(), "--db", db_, "--format", "json"});
  ASSERT_EQ(resumed.exit_code, 0) << resumed.err;
  const json doc = json::parse(resumed.out);
  ASSERT_EQ(doc["history"].size(), whole["history"].size());
  for (std::size_t i = 0; i < doc["history"].size(); ++i) {
    for (const char* field : {"design", "objective", "uncertainty", "fidelity", "stage", "feasible"}) {
      EXPECT_EQ(doc["history"][i][field], whole["history"][i][field])
          << "evaluation " << i + 1 << ": " << field;
    }
  }
  EXPECT_EQ(doc["optimum_set"], whole["optimum_set"]);
  EXPECT_EQ(doc["best"]["evaluation"], whole["best"]["evaluation"]);
}

TEST_F(OptimiseTest, AFailedEvaluationIsRecordedCountedAndInfeasible) {
  // A packing file is read when a job runs: its granule (radius 1.5 mm at r = 10 mm) fits
  // a bore of 23 mm or more, so designs below fail in the engine, not in the checks.
  const fs::path packing = dir_ / "pack.csv";
  std::ofstream(packing) << "0.01 0 0.05 0.0015\n";
  const json description = {
      {"name", "failing designs"},
      {"scene", granudamp::testing::packing_file_scene(packing)},
      {"variables", {{{"path", "link.inner_diameter_m"}, {"lower", 0.01}, {"upper", 0.04}}}},
      {"objective", {{"quantity", "damping_effect_dB"}, {"goal", "maximise"}}},
      {"max_evaluations", 6}};
  const json doc = optimise(description);
  // The grid's cell centres are 15, 25 and 35 mm: the first fails.
  int failed = 0;
  for (const json& row : doc["history"]) {
    const double bore_m = row["design"]["link.inner_diameter_m"];
    if (bore_m < 0.023) {
      ++failed;
      EXPECT_TRUE(row["objective"].is_null()) << row.dump();
      EXPECT_FALSE(row["feasible"].get<bool>());
      EXPECT_NE(row["error"].get<std::string>().find("failed"), std::string::npos) << row.dump();
    } else {
      EXPECT_TRUE(row["feasible"].get<bool>()) << row.dump();
    }
  }
  EXPECT_GE(failed, 1);
  EXPECT_EQ(doc["evaluations"], doc["history"].size()) << "failed ones count";
  EXPECT_EQ(doc["status"], "succeeded");
  EXPECT_GE(doc["best"]["design"]["link.inner_diameter_m"].get<double>(), 0.023);
}

TEST_F(OptimiseTest, TheCommandPrintsTheBestDesignAndTheBaseScene) {
  const Finished f = granudamp({"optimise", write(bare_link_optimisation("LN_BOBYQA", 40)).string(),
                                "--db", db_, "--workers", "1"});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  // 18.0041 kg printed with 6 digits; the tolerance of the tests above.
  const std::size_t at = f.out.find("link.mass_kg = ");
  ASSERT_NE(at, std::string::npos) << f.out;
  EXPECT_NEAR(std::stod(f.out.substr(at + 15)), kResonantMass_kg, 0.1) << f.out;
  EXPECT_NE(f.out.find("best design (evaluation"), std::string::npos) << f.out;
  EXPECT_NE(f.out.find("base scene as given"), std::string::npos) << f.out;
  EXPECT_NE(f.err.find("evaluations, best bare_transmissibility_dB"), std::string::npos) << f.err;
  // Again: the stored answer, at once.
  const auto started = Clock::now();
  const Finished again =
      granudamp({"optimise", write(bare_link_optimisation("LN_BOBYQA", 40)).string(), "--db", db_});
  EXPECT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(again.out, f.out);
  EXPECT_LT(Clock::now() - started, 5s) << "answered from the store";
}

TEST_F(OptimiseTest, CancellingInTheStoreStopsARunningOptimisationWithinASecond) {
  // Long jobs (2 s of simulated time), so that the cancel falls in the middle of one.
  const json description = tiny_dem_optimisation("cancel", "LN_SBPLX", 2.0, 4);
  const sweeper::Optimisation opt = sweeper::parse_optimisation(description.dump(), dir_);
  std::int64_t id = 0;
  {
    Store store(db_);
    id = sweeper::queue_optimisation(store, opt);
  }
  auto end = std::async(std::launch::async, [&] {
    return sweeper::run_optimisation(db_, id, local_pool(db_, 1), nullptr);
  });
  Store store(db_);
  const auto deadline = Clock::now() + 60s;
  while (Clock::now() < deadline &&
         store.queue().jobs_after({0, granudamp::results::JobStatus::running}, 0, 1).empty()) {
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_FALSE(store.queue().jobs_after({0, granudamp::results::JobStatus::running}, 0, 1).empty());
  ASSERT_TRUE(store.optimisations().cancel_optimisation(id));
  const auto cancelled_at = Clock::now();
  ASSERT_EQ(end.wait_for(5s), std::future_status::ready);
  // Watched every 0.25 s and the engine's flag every few hundred steps: within a second.
  EXPECT_LT(Clock::now() - cancelled_at, 1s);
  EXPECT_EQ(end.get(), sweeper::OptimisationEnd::cancelled);
  EXPECT_EQ(store.optimisations().optimisation(id)->status,
            granudamp::results::JobStatus::cancelled);
  EXPECT_TRUE(store.queue().jobs_after({0, granudamp::results::JobStatus::running}, 0, 1).empty())
      << "no job is left running";
  // Cancelled stays cancelled: running it again does nothing.
  EXPECT_EQ(sweeper::run_optimisation(db_, id, local_pool(db_, 1), nullptr),
            sweeper::OptimisationEnd::cancelled);
  EXPECT_FALSE(store.optimisations().cancel_optimisation(12345)) << "no such optimisation";
}

// ---------------------------------------------------------------------------------------
// (d) Bad descriptions: refused by the real process, exit code 2, the pointer and what is
// accepted on stderr, nothing stored.

struct BadCase {
  const char* what;
  std::function<void(json&)> spoil;
  const char* pointer;
  const char* accepted;  // a piece of the message that says what would be accepted
};

TEST_F(OptimiseTest, BadDescriptionsAreRefusedWithTheirPointerAndNothingIsStored) {
  const std::vector<BadCase> cases = {
      {"empty bounds", [](json& d) { d["variables"][0]["upper"] = 5; }, "/variables/0/upper",
       "upper above lower"},
      {"lower above upper", [](json& d) { d["variables"][0]["lower"] = 60; }, "/variables/0/lower",
       "lower below upper"},
      {"unknown path", [](json& d) { d["variables"][0]["path"] = "link.mas_kg"; },
       "/variables/0/path", "mass_kg"},
      {"value the scene refuses", [](json& d) { d["variables"][0]["lower"] = -1; },
       "/variables/0/lower", "link.mass_kg = -1"},
      {"unknown algorithm", [](json& d) { d["algorithm"] = "LN_SIMPLEX"; }, "/algorithm",
       "LN_SBPLX"},
      {"budget zero", [](json& d) { d["max_evaluations"] = 0; }, "/max_evaluations", "minimum 1"},
      {"log scale through zero",
       [](json& d) {
         d["variables"][0]["scale"] = "log";
         d["variables"][0]["lower"] = 0;
       },
       "/variables/0/lower", "lower > 0"},
      {"start outside the bounds", [](json& d) { d["variables"][0]["start"] = 51; },
       "/variables/0/start", "from 5 to 50"},
      {"constraint on an unknown quantity",
       [](json& d) {
         d["constraints"] = {{{"path", "damping_efect_dB"}, {"max", 1}}};
       },
       "/constraints/0/path", "damping_effect_dB"},
      {"unknown objective quantity", [](json& d) { d["objective"]["quantity"] = "T_dB"; },
       "/objective/quantity", "transmissibility_dB"},
  };
  for (const BadCase& c : cases) {
    json description = bare_link_optimisation("default", 10);
    c.spoil(description);
    const Finished f = granudamp({"optimise", write(description).string(), "--db", db_});
    EXPECT_EQ(f.exit_code, 2) << c.what << ": " << f.err;
    EXPECT_NE(f.err.find(c.pointer), std::string::npos) << c.what << ": " << f.err;
    EXPECT_NE(f.err.find(c.accepted), std::string::npos) << c.what << ": " << f.err;
    EXPECT_FALSE(fs::exists(db_)) << c.what << ": refused before the database was opened";
  }
}

TEST_F(OptimiseTest, MalformedJsonAndSchemaViolationsAreInvalidDescriptions) {
  EXPECT_THROW(sweeper::parse_optimisation("{", dir_), sweeper::InvalidDescription);
  json description = bare_link_optimisation("default", 10);
  description["objective"]["goal"] = "maximize";
  EXPECT_THROW(sweeper::parse_optimisation(description.dump(), dir_), sweeper::InvalidDescription);
  // A well-formed description that cannot run is another Error (HTTP 422, not 400).
  description = bare_link_optimisation("default", 10);
  description["variables"][0]["path"] = "link.mas_kg";
  try {
    sweeper::parse_optimisation(description.dump(), dir_);
    FAIL() << "accepted an unknown path";
  } catch (const sweeper::InvalidDescription&) {
    FAIL() << "an unknown path is not a schema violation";
  } catch (const granudamp::Error& e) {
    EXPECT_EQ(e.pointer(), "/variables/0/path");
  }
}

}  // namespace
