// The optimiser that knows noise and fidelity (docs/optimise.md "Noise and fidelity";
// issue 37 §2): an optimum set on a closed form with injected noise of known size,
// successive halving that keeps the true best across a two-fidelity problem, the
// confirmation's uncertainty from its repeats, the polish ending inside the noise, the
// CPU-hour budget and its plan per rung, exact replay, and a stopped run resumed.
//
// The objective here is a closed form, not a simulation: a runner in this file claims each
// job from a real store and finishes it with f(design, fidelity) plus Gaussian noise of a
// stated size, and reports that size as the result's damping_effect_uncertainty_dB, as
// the engine reports its own (engine/uncertainty.hpp). The truth is then known exactly,
// which a DEM objective never is. The noise of a job is a function of its identity, so a
// job run again gives the same value, as a deterministic engine does.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>
#include <chrono>

#include "results/store.hpp"
#include "sweeper/optimise/optimisation.hpp"
#include "sweeper/planning/plan_estimate.hpp"
#include "temp_dir_fixture.hpp"

namespace {

using nlohmann::json;
using granudamp::results::Store;
namespace sweeper = granudamp::sweeper;

// The truth: the damping effect over mu1 (granules.friction_wall), largest at kBest_mu.
constexpr double kBest_mu = 0.25;
constexpr double kPeak_dB = 3.0, kCurvature_dB = 20.0;
double truth_dB(double mu) { return kPeak_dB - kCurvature_dB * (mu - kBest_mu) * (mu - kBest_mu); }

// Durations that tell the fidelities apart in the jobs' scenes.
constexpr double kLow_s = 0.05, kHigh_s = 0.3;

std::uint64_t fnv1a(const std::string& text) {
  std::uint64_t h = 1469598103934665603ull;
  for (const unsigned char c : text) h = (h ^ c) * 1099511628211ull;
  return h;
}

struct NoisyClosedForm {
  std::string db;
  std::uint64_t noise_seed = 1;
  // The objective and the standard deviation of its noise at a job's (mu, duration).
  std::function<double(double mu, double duration_s)> value_dB;
  std::function<double(double duration_s)> sigma_dB;
  int* claimed = nullptr;   // jobs this runner finished
  int stop_after_sweeps = 0;  // > 0: raise `stop` once this many sweeps have run (a kill)
  std::atomic<bool>* stop = nullptr;
  int* sweeps = nullptr;

  sweeper::RunEnd operator()(std::int64_t sweep_id, const std::atomic<bool>& halt) const {
    Store store(db);
    while (!halt.load()) {
      const auto job = store.queue().claim_job("noisy", 30, sweep_id);
      if (!job) {
        if (sweeps != nullptr && ++*sweeps == stop_after_sweeps && stop != nullptr) {
          // As a kill would: the run is told to stop here, and this sweep does not count
          // as finished until the run has seen it (its watcher looks every 0.25 s).
          *stop = true;
          for (int i = 0; i < 500 && !halt.load(); ++i) {
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
          }
          return sweeper::RunEnd::stopped;
        }
        return sweeper::RunEnd::finished;
      }
      const json scene = json::parse(job->scene_json);
      const double mu = scene["granules"]["friction_wall"];
      const double duration_s = scene["numerics"]["duration_s"];
      std::mt19937_64 random(noise_seed ^ fnv1a(job->identity));
      std::normal_distribution<double> normal(0, 1);
      const double sigma = sigma_dB(duration_s);
      const double d = value_dB(mu, duration_s) + sigma * normal(random);
      granudamp::results::JobOutput out;
      out.result_json = json{{"damping_effect_dB", d}, {"damping_effect_uncertainty_dB", sigma}}.dump();
      out.scalars = {{"damping_effect_dB", d},
                     {"damping_effect_uncertainty_dB", sigma},
                     {"uncertainty.seed_scatter_dB", 0.0}};
      store.queue().finish_job(job->job_id, "noisy", out);
      if (claimed != nullptr) ++*claimed;
    }
    return sweeper::RunEnd::stopped;
  }
};

// A damper with four granules (the parse checks each bound through the scene loader; no
// job of it runs the engine here), mu1 the one variable.
json noisy_optimisation(const std::string& name, int budget) {
  return {{"name", name},
          {"scene",
           {{"kind", "damper"},
            {"excitation", {{"frequency_Hz", 230}, {"acceleration_m_s2", 1.0}}},
            {"granules", {{"count", 4}, {"restitution", 0.5}}},
            {"numerics", {{"duration_s", kHigh_s}}}}},
          {"variables", {{{"path", "granules.friction_wall"}, {"lower", 0.05}, {"upper", 0.6}}}},
          {"objective", {{"quantity", "damping_effect_dB"}, {"goal", "maximise"}}},
          {"max_evaluations", budget}};
}

json two_fidelities(double keep) {
  return json::array({{{"name", "short"}, {"set", {{"numerics.duration_s", kLow_s}}}, {"keep", keep}},
                      {{"name", "long"}, {"set", {{"numerics.duration_s", kHigh_s}}}}});
}

class OptimiseNoise : public granudamp::testing::TempDirTest {
 protected:
  OptimiseNoise() : TempDirTest("granudamp_noise_", "results.sqlite") {}

  json optimise(const json& description, const NoisyClosedForm& runner, const std::string& db,
                const std::atomic<bool>* stop = nullptr,
                sweeper::OptimisationEnd expected = sweeper::OptimisationEnd::succeeded) {
    const sweeper::Optimisation opt = sweeper::parse_optimisation(description.dump(), dir_);
    Store store(db);
    const std::int64_t id = sweeper::queue_optimisation(store, opt);
    EXPECT_EQ(sweeper::run_optimisation(db, id, runner, stop), expected);
    return json::parse(sweeper::optimisation_json(store, id));
  }

  NoisyClosedForm runner(double sigma_dB, std::uint64_t noise_seed = 1) const {
    NoisyClosedForm r;
    r.db = db_;
    r.noise_seed = noise_seed;
    r.value_dB = [](double mu, double) { return truth_dB(mu); };
    r.sigma_dB = [sigma_dB](double) { return sigma_dB; };
    return r;
  }
};

std::vector<double> designs_of(const json& doc, const std::vector<int>& evaluations) {
  std::vector<double> mu;
  for (const int e : evaluations) {
    mu.push_back(doc["history"][e - 1]["design"]["granules.friction_wall"].get<double>());
  }
  return mu;
}

// ---------------------------------------------------------------------------------------

// Noise of 0.05 dB, about the seed scatter of a random bed (docs/accuracy.md): the
// reported optimum set brackets the true optimum mu = 0.25 in at least 9 of 10 noise
// seeds (the figure; a set of 2u-indistinguishable designs should miss it about 1
// time in 20), and it is informative: no member is truly worse than the optimum by more
// than 8 sigma (membership allows 2 sqrt 2 sigma behind the observed best, which itself
// may be about 2 sigma lucky and the member 2 sigma unlucky: 6.8 sigma).
TEST_F(OptimiseNoise, TheOptimumSetContainsTheTrueOptimumInNineOfTenNoiseSeeds) {
  constexpr double kSigma_dB = 0.05;
  int bracketed = 0;
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    const std::string db = (dir_ / ("noise-" + std::to_string(seed) + ".sqlite")).string();
    NoisyClosedForm r = runner(kSigma_dB, seed);
    r.db = db;
    const json doc = optimise(noisy_optimisation("noisy", 20), r, db);
    const std::vector<int> set = doc["optimum_set"].get<std::vector<int>>();
    ASSERT_FALSE(set.empty()) << doc.dump();
    EXPECT_NE(std::find(set.begin(), set.end(), doc["best"]["evaluation"].get<int>()), set.end())
        << "the best is in its own set";
    const std::vector<double> mu = designs_of(doc, set);
    const auto [low, high] = std::minmax_element(mu.begin(), mu.end());
    if (*low <= kBest_mu && kBest_mu <= *high) ++bracketed;
    for (const double m : mu) {
      EXPECT_GT(truth_dB(m), kPeak_dB - 8 * kSigma_dB) << "seed " << seed << ": mu " << m;
    }
    // Each evaluation's uncertainty is the injected noise (one run, no seed term).
    for (const json& row : doc["history"]) EXPECT_DOUBLE_EQ(row["uncertainty"].get<double>(), kSigma_dB);
  }
  std::cout << "the optimum set brackets mu = " << kBest_mu << " in " << bracketed
            << " of 10 noise seeds\n";
  EXPECT_GE(bracketed, 9);
}

// Without noise the set is the best alone (every other design is worse by more than 0),
// so the set is not everything that was evaluated.
TEST_F(OptimiseNoise, WithoutNoiseTheOptimumSetIsTheBestAlone) {
  const json doc = optimise(noisy_optimisation("exact", 20), runner(0), db_);
  EXPECT_EQ(doc["optimum_set"], json::array({doc["best"]["evaluation"]}));
  EXPECT_NEAR(doc["best"]["design"]["granules.friction_wall"].get<double>(), kBest_mu, 1e-3);
}

// The low fidelity is biased (+1 dB per unit of mu away from the optimum: a truncated run
// favouring stickier beds, say) so that it ranks the grid point mu = 0.2975 above the
// truly better 0.2425 (grid of 10 cell centres on 0.05-0.6). Promotion of the best 20 %
// (2 designs) keeps 0.2425; the top fidelity then finds it best and the polish ends near
// 0.25. Taking the low fidelity's best alone would have started from the wrong cell.
TEST_F(OptimiseNoise, PromotionKeepsTheTrueBestOfATwoFidelityProblem) {
  json description = noisy_optimisation("two fidelities", 20);
  description["fidelities"] = two_fidelities(0.2);
  NoisyClosedForm r = runner(0);
  r.value_dB = [](double mu, double duration_s) {
    return truth_dB(mu) + (duration_s < 0.1 ? 1.0 * (mu - kBest_mu) : 0.0);
  };
  const json doc = optimise(description, r, db_);
  std::vector<double> grid, promoted;
  double low_best_mu = 0, low_best = -1e9;
  for (const json& row : doc["history"]) {
    const double mu = row["design"]["granules.friction_wall"];
    if (row["stage"] == "grid") {
      EXPECT_EQ(row["fidelity"], 0);
      grid.push_back(mu);
      if (row["objective"].get<double>() > low_best) {
        low_best = row["objective"];
        low_best_mu = mu;
      }
    }
    if (row["stage"] == "promoted") {
      EXPECT_EQ(row["fidelity"], 1);
      promoted.push_back(mu);
    }
    if (row["stage"] == "polish") {
      EXPECT_EQ(row["fidelity"], 1);
    }
  }
  ASSERT_EQ(grid.size(), 10u);
  EXPECT_DOUBLE_EQ(low_best_mu, 0.2975) << "the low fidelity ranks the wrong cell first";
  ASSERT_EQ(promoted.size(), 2u) << "ceil(0.2 x 10), nothing else within a noise of 0";
  EXPECT_NE(std::find(promoted.begin(), promoted.end(), 0.2425), promoted.end());
  EXPECT_EQ(doc["best"]["design"].size(), 1u);
  EXPECT_NEAR(doc["best"]["design"]["granules.friction_wall"].get<double>(), kBest_mu, 0.01);
  // The best is of the top fidelity, never of the biased one.
  EXPECT_EQ(doc["history"][doc["best"]["evaluation"].get<int>() - 1]["fidelity"], 1);
  EXPECT_EQ(doc["rungs"][0]["evaluations"], 10);
  EXPECT_EQ(doc["rungs"][0]["name"], "short");
}

// Noise at the low fidelity that it cannot rank through: every design within 2 combined u
// of the rung's best is promoted as well as the planned share, so the cut is never made
// inside the noise.
TEST_F(OptimiseNoise, DesignsWithinTheNoiseOfARungsBestArePromotedBeyondItsShare) {
  constexpr double kLowSigma_dB = 0.2;
  json description = noisy_optimisation("noisy low rung", 30);
  description["fidelities"] = two_fidelities(0.1);
  NoisyClosedForm r = runner(0);
  r.sigma_dB = [](double duration_s) { return duration_s < 0.1 ? kLowSigma_dB : 0.0; };
  const json doc = optimise(description, r, db_);
  double low_best = -1e9;
  for (const json& row : doc["history"]) {
    if (row["stage"] == "grid") low_best = std::max(low_best, row["objective"].get<double>());
  }
  std::size_t expected = 0, promoted = 0;
  for (const json& row : doc["history"]) {
    if (row["stage"] == "grid" &&
        low_best - row["objective"].get<double>() <= 2 * std::hypot(kLowSigma_dB, kLowSigma_dB)) {
      ++expected;
    }
    if (row["stage"] == "promoted") ++promoted;
  }
  EXPECT_GT(expected, 2u) << "the share alone, ceil(0.1 x 15) = 2, would cut inside the noise";
  EXPECT_EQ(promoted, expected);
}

// The confirmation runs the best designs again with 3 runs (seeds +0, +1, +2; the first
// is the run they had, reused). Its uncertainty takes the seed term from those runs:
// hypot(the jobs' own u, scatter / sqrt 3); and the answer is the best confirmed design.
TEST_F(OptimiseNoise, TheConfirmationTakesItsSeedTermFromItsRepeats) {
  constexpr double kSigma_dB = 0.05;
  json description = noisy_optimisation("confirmed", 12);
  description["confirm"] = {{"designs", 2}, {"repeats", 3}};
  int claimed = 0;
  NoisyClosedForm r = runner(kSigma_dB);
  r.claimed = &claimed;
  const json doc = optimise(description, r, db_);
  const json& history = doc["history"];
  ASSERT_GE(history.size(), 3u);
  std::vector<json> confirmations;
  for (const json& row : history) {
    if (row["stage"] == "confirm") confirmations.push_back(row);
  }
  ASSERT_EQ(confirmations.size(), 2u);
  EXPECT_EQ(history.back()["stage"], "confirm") << "confirmed last";
  for (const json& c : confirmations) {
    EXPECT_EQ(c["repeats"], 3);
    const double scatter = c["scatter"];
    EXPECT_GT(scatter, 0) << "three noisy runs";
    EXPECT_NEAR(c["uncertainty"].get<double>(), std::hypot(kSigma_dB, scatter / std::sqrt(3.0)),
                1e-12);
  }
  EXPECT_EQ(doc["best"]["repeats"], 3) << "the answer is a confirmed design";
  // Each confirmation ran 2 new jobs; every other evaluation 1; the base scene 1.
  EXPECT_EQ(claimed, static_cast<int>(history.size()) - 2 + 2 * 2 + 1);
}

// With the error bars of 0.3 dB, a curvature of 20 dB over a 0.55 range shows only across
// a few grid cells: the polish's steps fall inside the noise and it stops (2d + 1 = 3
// evaluations in a row not beating the best by more than 2 combined u) before the budget.
TEST_F(OptimiseNoise, ThePolishEndsWhenItsStepsFallInsideTheNoise) {
  constexpr double kSigma_dB = 0.3;
  const json doc = optimise(noisy_optimisation("polish in noise", 60), runner(kSigma_dB), db_);
  const json& history = doc["history"];
  EXPECT_LT(history.size(), 60u) << "stopped inside the noise, not by the budget";
  int polish = 0;
  for (const json& row : history) polish += row["stage"] == "polish" ? 1 : 0;
  EXPECT_GE(polish, 3);
  // The last three polish evaluations: none beat the best before it beyond the noise.
  for (std::size_t i = history.size() - 3; i < history.size(); ++i) {
    const double before = history[i - 1]["best_so_far"];
    EXPECT_LE(history[i]["objective"].get<double>() - before,
              2 * std::hypot(kSigma_dB, kSigma_dB))
        << "evaluation " << history[i]["evaluation"];
  }
}

// granudamp plan's rungs, by hand for a budget of 20 with 2 confirmations: the grid has
// n = floor((20 - 2) / 2) = 9 cell centres at the low fidelity; ceil(0.34 x 9) = 4 are
// promoted; the polish has at most 20 - 2 - 9 - 4 = 5; 2 designs confirmed with 3 runs,
// 2 new jobs each. Every job is costed as the base scene at its fidelity, so the long
// rung's job costs more than the short one's by the ratio of their steps.
TEST_F(OptimiseNoise, ThePlanPerRungHasTheRunsSizesAndTheCostModelsTimes) {
  json description = noisy_optimisation("planned", 20);
  description["fidelities"] = two_fidelities(0.34);
  description["confirm"] = {{"designs", 2}, {"repeats", 3}};
  const sweeper::Optimisation opt = sweeper::parse_optimisation(description.dump(), dir_);
  const std::vector<sweeper::RungPlan> plan = sweeper::plan_rungs(opt);
  ASSERT_EQ(plan.size(), 5u);
  EXPECT_EQ(plan[0].name, "base scene at long");
  EXPECT_EQ(plan[1].name, "grid at short");
  EXPECT_EQ(plan[1].evaluations, 9);
  EXPECT_EQ(plan[2].name, "promoted to long");
  EXPECT_EQ(plan[2].evaluations, 4);
  EXPECT_EQ(plan[3].evaluations, 5);
  EXPECT_EQ(plan[4].evaluations, 2);
  EXPECT_EQ(plan[4].jobs, 4);
  const double short_job = plan[1].cpu_s / plan[1].jobs, long_job = plan[2].cpu_s / plan[2].jobs;
  EXPECT_GT(short_job, 0);
  // The cost model is per step (engine/accuracy_plan.cpp): the same bed and time step, so
  // the ratio is that of settling plus excitation, (settle + 0.3 s) / (settle + 0.05 s).
  const double settle_s = json::parse(opt.base_scene_json)["numerics"]["settle_max_s"];
  EXPECT_NEAR(long_job / short_job, (settle_s + kHigh_s) / (settle_s + kLow_s), 1e-9);
  EXPECT_DOUBLE_EQ(plan[0].cpu_s, long_job);
  // The same through the planner the command line prints.
  const std::filesystem::path file = dir_ / "planned.json";
  std::ofstream(file) << description.dump();
  const sweeper::Estimate estimate = sweeper::estimate_file(file, false, 4);
  ASSERT_EQ(estimate.rungs.size(), 5u);
  // Wall times on 4 workers: a rung's jobs side by side, ceil(jobs / 4) rounds of one job;
  // the polish one design after the other, whatever the workers.
  EXPECT_DOUBLE_EQ(sweeper::rung_wall_s(estimate.rungs[1], 4), 3 * short_job);  // 9 jobs
  EXPECT_DOUBLE_EQ(sweeper::rung_wall_s(estimate.rungs[2], 4), 1 * long_job);   // 4 jobs
  EXPECT_TRUE(estimate.rungs[3].one_at_a_time);
  EXPECT_DOUBLE_EQ(sweeper::rung_wall_s(estimate.rungs[3], 4), 5 * long_job);
  EXPECT_DOUBLE_EQ(sweeper::rung_wall_s(estimate.rungs[4], 4), 1 * long_job);   // 4 jobs
  double total = 0;
  for (const sweeper::RungPlan& r : plan) total += r.cpu_s;
  EXPECT_DOUBLE_EQ(estimate.total_cpu_s, total);
  EXPECT_NE(sweeper::estimate_text(estimate).find("promoted to long: 4 evaluation(s)"),
            std::string::npos)
      << sweeper::estimate_text(estimate);
}

// A CPU-hour budget of four long jobs' predicted time: the run stops where the next
// evaluation would pass it, having charged what its jobs were predicted to cost.
TEST_F(OptimiseNoise, TheCpuHourBudgetStopsTheRunWhereTheNextEvaluationWouldPassIt) {
  json description = noisy_optimisation("cpu budget", 40);
  const double job_cpu_s =
      sweeper::plan_rungs(sweeper::parse_optimisation(description.dump(), dir_)).front().cpu_s;
  ASSERT_GT(job_cpu_s, 0);
  description["max_cpu_hours"] = 4.5 * job_cpu_s / 3600;
  const json doc = optimise(description, runner(0), db_);
  EXPECT_EQ(doc["history"].size(), 3u) << "the base scene and three evaluations fit in 4.5 jobs";
  EXPECT_NEAR(doc["planned_cpu_s"].get<double>(), 4 * job_cpu_s, 1e-9 * job_cpu_s);
  EXPECT_EQ(doc["status"], "succeeded");
}

// Replay: the same optimisation again adds nothing; a renamed one replays the same path
// from reused jobs, bit for bit, without a job being run.
TEST_F(OptimiseNoise, AMultiFidelityRunIsReplayedExactlyFromTheStore) {
  json description = noisy_optimisation("replayed", 20);
  description["fidelities"] = two_fidelities(0.3);
  description["confirm"] = {{"designs", 2}, {"repeats", 3}};
  int claimed = 0;
  NoisyClosedForm r = runner(0.05);
  r.claimed = &claimed;
  const json first = optimise(description, r, db_);
  const int ran = claimed;
  ASSERT_GT(ran, 0);
  description["name"] = "replayed, renamed";
  const json second = optimise(description, r, db_);
  EXPECT_EQ(claimed, ran) << "every job of the renamed run was reused";
  ASSERT_EQ(second["history"].size(), first["history"].size());
  for (std::size_t i = 0; i < first["history"].size(); ++i) {
    json a = first["history"][i], b = second["history"][i];
    for (json* row : {&a, &b}) {
      row->erase("sweep_id");
      row->erase("planned_cpu_s");  // the renamed run queued nothing that ran
    }
    EXPECT_EQ(a, b) << "evaluation " << i + 1;
  }
  EXPECT_EQ(second["optimum_set"], first["optimum_set"]);
  EXPECT_EQ(second["planned_cpu_s"], 0.0);
}

// Stopped after its second sweep (the grid and the base, then the promotion) as a kill
// would stop it, then run again: it resumes from the stored history and ends with the
// uninterrupted run's history, bit for bit.
TEST_F(OptimiseNoise, AStoppedMultiFidelityRunResumesToTheUninterruptedHistory) {
  json description = noisy_optimisation("resumed", 20);
  description["fidelities"] = two_fidelities(0.3);
  description["confirm"] = {{"designs", 2}, {"repeats", 3}};
  const std::string reference_db = (dir_ / "reference.sqlite").string();
  NoisyClosedForm reference = runner(0.05);
  reference.db = reference_db;
  const json whole = optimise(description, reference, reference_db);

  std::atomic<bool> stop{false};
  int sweeps = 0;
  NoisyClosedForm interrupted = runner(0.05);
  interrupted.stop = &stop;
  interrupted.sweeps = &sweeps;
  interrupted.stop_after_sweeps = 2;
  const json part = optimise(description, interrupted, db_, &stop, sweeper::OptimisationEnd::stopped);
  EXPECT_EQ(part["status"], "queued");
  EXPECT_LT(part["history"].size(), whole["history"].size());
  EXPECT_GE(part["history"].size(), 1u);
  stop = false;
  const json resumed = optimise(description, runner(0.05), db_);
  ASSERT_EQ(resumed["history"].size(), whole["history"].size());
  for (std::size_t i = 0; i < whole["history"].size(); ++i) {
    json a = whole["history"][i], b = resumed["history"][i];
    // (What the resumed run charges differs: the jobs that finished before the stop are
    // reused by it, and cost it nothing.)
    for (json* row : {&a, &b}) {
      row->erase("sweep_id");
      row->erase("planned_cpu_s");
    }
    EXPECT_EQ(a, b) << "evaluation " << i + 1;
  }
  EXPECT_EQ(resumed["best"]["evaluation"], whole["best"]["evaluation"]);
}

// An optimisation stored before version 12 (its evaluations without stage, fidelity,
// repeats and uncertainty: the migration's defaults) and stopped: run again, it replays
// every stored evaluation (they ran at the one fidelity with the description's repeats)
// and runs no job. (Without noise: an old evaluation had no uncertainty, so with noise
// the polish would not have stopped where this one does, and the path would go on.)
TEST_F(OptimiseNoise, EvaluationsStoredBeforeVersion12AreReplayed) {
  json description = noisy_optimisation("from version 11", 10);
  description["repeats"] = 2;
  int claimed = 0;
  NoisyClosedForm r = runner(0);
  r.claimed = &claimed;
  const json before = optimise(description, r, db_);
  const int ran = claimed;
  {
    sqlite3* db = nullptr;
    ASSERT_EQ(sqlite3_open(db_.c_str(), &db), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(db,
                           "UPDATE optimisation_iterations SET stage = '', fidelity = 0, "
                           "repeats = 1, uncertainty = NULL, planned_cpu_s = 0; "
                           "UPDATE optimisations SET status = 'queued', finished_unix_s = NULL",
                           nullptr, nullptr, nullptr),
              SQLITE_OK)
        << sqlite3_errmsg(db);
    sqlite3_close(db);
  }
  const json after = optimise(description, r, db_);
  EXPECT_EQ(claimed, ran) << "every evaluation answered from the stored history";
  ASSERT_EQ(after["history"].size(), before["history"].size());
  for (std::size_t i = 0; i < after["history"].size(); ++i) {
    EXPECT_EQ(after["history"][i]["objective"], before["history"][i]["objective"]);
    EXPECT_EQ(after["history"][i]["stage"], "") << "kept as stored";
  }
}

// Refusals: fidelities with a named algorithm, a fidelity on a design variable, a bad
// fidelity value, a confirmation with no more runs than the evaluations have.
TEST_F(OptimiseNoise, BadFidelitiesAndConfirmationsAreRefusedWithTheirPointer) {
  const auto refused_at = [&](json description) {
      try {
      sweeper::parse_optimisation(description.dump(), dir_);
    } catch (const granudamp::Error& e) {
      return e.pointer() + " | " + e.what();
    }
    return std::string("accepted");
  };
  json named = noisy_optimisation("named", 20);
  named["fidelities"] = two_fidelities(0.3);
  named["algorithm"] = "LN_SBPLX";
  EXPECT_EQ(refused_at(named).rfind("/fidelities | ", 0), 0u) << refused_at(named);
  json on_variable = noisy_optimisation("on a variable", 20);
  on_variable["fidelities"] = json::array({{{"set", {{"granules.friction_wall", 0.3}}}}});
  EXPECT_EQ(refused_at(on_variable).rfind("/fidelities/0/set/granules.friction_wall | ", 0), 0u)
      << refused_at(on_variable);
  json bad_value = noisy_optimisation("bad value", 20);
  bad_value["fidelities"] = json::array({{{"set", {{"numerics.duration_s", -1}}}}});
  EXPECT_EQ(refused_at(bad_value).rfind("/fidelities/0/set | ", 0), 0u) << refused_at(bad_value);
  json few_runs = noisy_optimisation("few runs", 20);
  few_runs["repeats"] = 3;
  few_runs["confirm"] = {{"designs", 1}, {"repeats", 3}};
  EXPECT_EQ(refused_at(few_runs).rfind("/confirm/repeats | ", 0), 0u) << refused_at(few_runs);
  json all_confirmed = noisy_optimisation("all confirmed", 2);
  all_confirmed["confirm"] = {{"designs", 2}, {"repeats", 2}};
  EXPECT_EQ(refused_at(all_confirmed).rfind("/confirm/designs | ", 0), 0u)
      << refused_at(all_confirmed);
}

}  // namespace
