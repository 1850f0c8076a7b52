// The accuracy planner (engine/accuracy_plan.hpp) and its estimates
// (sweeper/planning/plan_estimate.hpp): the choice is the cheapest measured setting meeting the
// target, the loader applies it and only it, the cost model counts what the engine runs.
#include "engine/accuracy_plan.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "engine/error.hpp"
#include "engine/io/scene_json.hpp"
#include "sweeper/planning/plan_estimate.hpp"
#include "sweeper/sweeps/sweep.hpp"
#include "test_scenes.hpp"

namespace granudamp {
namespace {

using nlohmann::json;

// 20 coarse granules on the lattice in a short link: every figure below is cheap.
DamperScene small_scene() {
  DamperScene s = testing::small_damper(20);
  s.numerics.settle_max_s = 0.02;
  return s;
}

json small_scene_json(double accuracy_dB) {
  json scene = io::scene_to_json(Scene(small_scene()));
  scene["numerics"]["accuracy_dB"] = accuracy_dB;
  return scene;
}

TEST(AccuracyPlan, TheChoiceIsTheCheapestSettingWhosePromiseMeetsTheTarget) {
  const DamperScene s = small_scene();
  const auto candidates = plan_candidates(s, 1.0, true);
  ASSERT_FALSE(candidates.empty());
  for (const AccuracyPlan& target : candidates) {
    for (bool allow : {false, true}) {
      const auto chosen = choose_plan(s, target.promised_error_dB, allow);
      if (!allow && target.changes_bed) continue;
      ASSERT_TRUE(chosen) << target.setting;
      EXPECT_LE(chosen->promised_error_dB, target.promised_error_dB);
      EXPECT_TRUE(allow || !chosen->changes_bed) << "a bed change only when allowed";
      for (const AccuracyPlan& other : plan_candidates(s, 1.0, allow)) {
        if (other.promised_error_dB <= target.promised_error_dB) {
          EXPECT_LE(chosen->predicted_cpu_s, other.predicted_cpu_s) << other.setting;
        }
      }
    }
  }
}

// The cost model by hand: granules x (settle_max_s + duration) / dt particle-steps at the
// fitted rate, dt the setting's fraction of the scene's automatic step.
TEST(AccuracyPlan, ThePredictionIsGranuleStepsOverTheFittedRate) {
  const DamperScene s = small_scene();
  const double auto_dt = time_step_bounds(s).auto_time_step_s;
  const auto candidates = plan_candidates(s, 1.0, false);
  // Every row of the bed's study bed (20 granules: the quick bed's), in the table's order.
  ASSERT_EQ(study_bed_of(20).bed, StudyBed::quick);
  const auto candidate_row = [](const MeasuredSetting& m) {
    return m.youngs_modulus_factor == 1.0 && m.bed == StudyBed::quick;
  };
  ASSERT_EQ(candidates.size(), [&] {
    std::size_t n = 0;
    for (const MeasuredSetting& m : measured_settings()) n += candidate_row(m);
    return n;
  }());
  std::size_t i = 0;
  for (const MeasuredSetting& m : measured_settings()) {
    if (!candidate_row(m)) continue;
    const AccuracyPlan& p = candidates[i++];
    EXPECT_EQ(p.setting, std::string(m.name) + " (measured on " + m.measured_on + ")");
    EXPECT_DOUBLE_EQ(p.time_step_s, m.time_step_fraction_of_auto * auto_dt);
    EXPECT_DOUBLE_EQ(p.duration_s, m.duration_s);
    EXPECT_EQ(p.granules, 20);
    const double steps = (0.02 + m.duration_s) / p.time_step_s;
    // The cost model's form (docs/accuracy.md "Cost model"), to rounding.
    const CostModel& model = cost_model();
    EXPECT_NEAR(p.predicted_cpu_s,
                steps * (model.seconds_per_step + 20 / model.particle_steps_per_s),
                1e-12 * p.predicted_cpu_s);
  }
}

// The engine runs no more steps than the model counts (the settle phase may stop early),
// on as many granules.
TEST(AccuracyPlan, TheModelCountsTheGranulesAndAtMostTheStepsTheEngineRuns) {
  DamperScene s = small_scene();
  s.numerics.duration_s = 0.02;
  s.numerics.steady_state_cycles = 2;
  const AccuracyPlan as_given = cost_as_given(s);
  EXPECT_FALSE(as_given.planned);
  RunOptions options;
  options.threads = 1;
  const DamperResult r = run_damper(s, options);
  EXPECT_EQ(as_given.granules, r.granule_count);
  const double ran = static_cast<double>(r.stats.steps);  // settle and excitation
  EXPECT_LE(ran, as_given.steps * (1 + 1e-9) + 2);
  EXPECT_GE(ran, 0.02 / as_given.time_step_s);  // the excitation always runs in full
}

TEST(AccuracyPlan, TheLoaderAppliesTheChoiceAndLoadingItsCanonicalFormAgainChangesNothing) {
  const double target = 1e3;  // every setting meets it: the cheapest wins
  const Scene loaded = io::parse_scene(small_scene_json(target).dump());
  const DamperScene& d = std::get<DamperScene>(loaded);
  const auto chosen = choose_plan(small_scene(), target);
  ASSERT_TRUE(chosen);
  EXPECT_FALSE(chosen->changes_bed);
  ASSERT_TRUE(d.numerics.time_step_s);
  EXPECT_DOUBLE_EQ(*d.numerics.time_step_s, chosen->time_step_s);
  EXPECT_DOUBLE_EQ(d.numerics.duration_s, chosen->duration_s);
  EXPECT_EQ(d.granules.material.youngs_modulus_Pa,
            small_scene().granules.material.youngs_modulus_Pa)
      << "a run never changes the bed";
  const std::string canonical = io::canonical_scene_json(loaded);
  EXPECT_EQ(io::canonical_scene_json(io::parse_scene(canonical)), canonical);
  EXPECT_NE(canonical.find("\"accuracy_dB\":1000"), std::string::npos) << "the target is kept";
  // What result.json carries (job_runner and `granudamp run`): the plan and its promise.
  json result = json::object();
  sweeper::add_accuracy_plan(result, loaded);
  EXPECT_EQ(result["accuracy_plan"]["setting"], chosen->setting);
  EXPECT_EQ(result["accuracy_plan"]["promised_error_dB"], chosen->promised_error_dB);
  EXPECT_EQ(result["accuracy_plan"]["target_dB"], target);
}

TEST(AccuracyPlan, ATargetFinerThanEveryMeasuredSettingIsRefusedWithTheFinest) {
  double finest = 1e9;
  for (const MeasuredSetting& m : measured_settings()) {
    if (m.youngs_modulus_factor == 1.0 && m.bed == StudyBed::quick) {
      finest = std::min(finest, m.error_dB);
    }
  }
  try {
    io::parse_scene(small_scene_json(finest / 2).dump());
    FAIL() << "accepted a target below every promise";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/numerics/accuracy_dB");
    EXPECT_NE(std::string(e.what()).find(number_text(finest)), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(io::parse_scene(small_scene_json(finest).dump()));
}

// A bed is judged by the study bed nearest its granule count on a log scale: the quick
// study's 582 granules or the paper study's 4,654-22,413; they meet at sqrt(582 x 4654),
// about 1,646.
TEST(AccuracyPlan, ABedIsJudgedByTheStudyBedNearestItsGranuleCount) {
  EXPECT_EQ(study_bed_of(20).bed, StudyBed::quick);
  EXPECT_EQ(study_bed_of(582).bed, StudyBed::quick);
  EXPECT_EQ(study_bed_of(1551).bed, StudyBed::quick) << "the quick scene's lattice";
  EXPECT_EQ(study_bed_of(1640).bed, StudyBed::quick);
  EXPECT_EQ(study_bed_of(1650).bed, StudyBed::paper);
  EXPECT_EQ(study_bed_of(16750).bed, StudyBed::paper) << "the paper's central bed";
  EXPECT_EQ(study_bed_of(1e6).bed, StudyBed::paper);
  for (const StudyBedFamily& b : study_beds()) {
    bool has_rows = false;
    for (const MeasuredSetting& m : measured_settings()) has_rows = has_rows || m.bed == b.bed;
    EXPECT_TRUE(has_rows) << b.name << " has no measured setting";
  }
}

// The paper scene (16,750 granules) is planned from the rows measured on the paper's beds,
// not the quick bed's: the quick bed's 0.2 s promises 0.061 dB, the paper beds measured up
// to 0.533 dB at 0.2 s (engine/accuracy_table.cpp).
TEST(AccuracyPlan, ThePaperSceneIsPlannedFromThePaperBedsRows) {
  const std::filesystem::path file =
      std::filesystem::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes" / "paper-calibrated.json";
  const DamperScene paper = std::get<DamperScene>(io::load_scene(file.string()));
  const auto candidates = plan_candidates(paper, 0.2);
  ASSERT_FALSE(candidates.empty());
  for (const AccuracyPlan& p : candidates) {
    EXPECT_NE(p.setting.find("(measured on paper)"), std::string::npos) << p.setting;
  }
  const auto chosen = choose_plan(paper, 0.2);
  ASSERT_TRUE(chosen);
  EXPECT_EQ(chosen->duration_s, 0.4) << "0.35 s promises 0.248 dB, 0.4 s 0.151";
  EXPECT_EQ(chosen->promised_error_dB, 0.151);
  EXPECT_NEAR(chosen->time_step_s, 0.9 * time_step_bounds(paper).auto_time_step_s, 1e-20);
  // 0.1 dB is finer than any duration measured there: refused with the finest, 0.121 dB.
  json scene = io::scene_to_json(Scene(paper));
  scene["numerics"]["accuracy_dB"] = 0.1;
  try {
    io::parse_scene(scene.dump());
    FAIL() << "0.1 dB accepted on the paper scene";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/numerics/accuracy_dB");
    const std::string what = e.what();
    EXPECT_NE(what.find("paper beds"), std::string::npos) << what;
    EXPECT_NE(what.find("0.121"), std::string::npos) << what;
  }
}

TEST(AccuracyPlan, AParticleSceneWithATargetIsRefused) {
  json scene = io::scene_to_json(Scene(testing::head_on_pair(0.1, 0.5, NormalTension::clip)));
  scene["numerics"]["accuracy_dB"] = 0.5;
  try {
    io::parse_scene(scene.dump());
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/numerics/accuracy_dB");
  }
}

// A sweep's estimate: one entry per job, closed-form jobs free, the total their sum, the
// largest promise over the planned jobs.
TEST(PlanEstimate, ASweepIsCostedJobByJobAndInAll) {
  json description = {{"name", "plan"},
                      {"scene", small_scene_json(1e3)},
                      {"axes", {{{"path", "granules.count"}, {"values", {0, 10, 20}}}}}};
  const sweeper::Estimate e =
      sweeper::estimate_sweep(sweeper::parse_sweep(description.dump(), std::filesystem::path()));
  ASSERT_EQ(e.jobs.size(), 3u);
  EXPECT_EQ(e.job_count, 3);
  EXPECT_TRUE(e.jobs[0].closed_form);
  EXPECT_EQ(e.jobs[0].plan.predicted_cpu_s, 0);
  EXPECT_EQ(e.jobs[1].plan.granules, 10);
  EXPECT_EQ(e.jobs[2].plan.granules, 20);
  for (const sweeper::JobEstimate& job : e.jobs) {
    if (job.closed_form) continue;
    EXPECT_NEAR(job.plan.predicted_cpu_s,
                job.plan.steps * (cost_model().seconds_per_step +
                                  job.plan.granules / cost_model().particle_steps_per_s),
                1e-12 * job.plan.predicted_cpu_s);
  }
  EXPECT_DOUBLE_EQ(e.total_cpu_s, e.jobs[1].plan.predicted_cpu_s + e.jobs[2].plan.predicted_cpu_s);
  ASSERT_TRUE(e.largest_promised_error_dB);
  EXPECT_EQ(*e.largest_promised_error_dB, choose_plan(small_scene(), 1e3)->promised_error_dB);
  EXPECT_EQ(e.unplanned_jobs, 0);
  const json j = sweeper::estimate_json(e);
  EXPECT_EQ(j["jobs"].size(), 3u);
  EXPECT_DOUBLE_EQ(j["predicted_cpu_s"].get<double>(), e.total_cpu_s);
  // The cost model says where it was measured (scripts/make_cost_model.sh).
  EXPECT_EQ(j["cost_model_origin"], cost_model().origin);
  EXPECT_NE(std::string(cost_model().origin).find("bench/cost_model_bench"), std::string::npos);
  EXPECT_NE(sweeper::estimate_text(e).find(std::string("cost model: ") + cost_model().origin),
            std::string::npos);
}

// A poured bed is not poured to be costed (docs/model.md "Packing generators"): by fill
// ratio its count is the lattice's, an upper bound, and the estimate says so; by mass or
// count it is the count asked for.
TEST(PlanEstimate, APouredBedByFillRatioIsCostedAtMostAtTheLatticesCount) {
  DamperScene s = small_scene();
  s.granules.count.reset();
  s.granules.fill_ratio = 0.5;
  s.granules.packing = PackingMethod::poured;
  const AccuracyPlan poured = cost_as_given(s);
  s.granules.packing = PackingMethod::lattice;
  const AccuracyPlan lattice = cost_as_given(s);
  EXPECT_TRUE(poured.granules_upper_bound);
  EXPECT_FALSE(lattice.granules_upper_bound);
  EXPECT_EQ(poured.granules, lattice.granules);
  s.granules.packing = PackingMethod::poured;
  s.granules.fill_ratio.reset();
  s.granules.count = 20;
  EXPECT_FALSE(cost_as_given(s).granules_upper_bound);

  json description = {{"name", "poured"}, {"scene", io::scene_to_json(Scene(small_scene()))}};
  description["scene"]["granules"].erase("count");
  description["scene"]["granules"]["fill_ratio"] = 0.5;
  description["scene"]["granules"]["packing"] = "poured";
  const sweeper::Estimate e =
      sweeper::estimate_sweep(sweeper::parse_sweep(description.dump(), std::filesystem::path()));
  ASSERT_EQ(e.jobs.size(), 1u);
  EXPECT_NE(sweeper::estimate_text(e).find(
                "at most " + std::to_string(static_cast<int>(lattice.granules)) + " granules"),
            std::string::npos)
      << sweeper::estimate_text(e);
  EXPECT_EQ(sweeper::estimate_json(e)["jobs"][0]["granules_upper_bound"], true);
}

}  // namespace
}  // namespace granudamp
