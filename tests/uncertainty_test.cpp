// The error bar of a damper result (engine/uncertainty.hpp, docs/results.md "The error
// bar"): each term from its source (the job's windows, the accuracy table's rows, the
// studies' seed scatter) and their combination, by hand values; then real runs, whose
// result carries the error bar and the warnings a user must see beside the number. How well
// 2u covers the real error is a measurement, not a test: docs/accuracy.md "The error bar"
// (and tests/error_bar_coverage_test.py on its committed export).
#include "engine/uncertainty.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <string>

#include "engine/accuracy_plan.hpp"
#include "engine/io/result_json.hpp"
#include "engine/simulate.hpp"
#include "test_scenes.hpp"

namespace granudamp {
namespace {

using testing::small_damper;

bool any_warning_with(const std::vector<std::string>& warnings, const std::string& part) {
  for (const std::string& w : warnings) {
    if (w.find(part) != std::string::npos) return true;
  }
  return false;
}

// The quick scene's kind of bed: 6 mm lead poured at random.
DamperScene random_bed() {
  DamperScene s = small_damper(40);
  s.granules.packing = PackingMethod::random;
  return s;
}

TEST(Uncertainty, TheTermsCombineInQuadrature) {
  // sqrt(0.03^2 + 0.04^2 + 0^2) = 0.05 exactly; an absent term counts 0.
  EXPECT_NEAR(combined_uncertainty_dB(0.03, 0.04, 0), 0.05, 1e-15);
  EXPECT_NEAR(combined_uncertainty_dB(std::nullopt, 0.04, 0.03), 0.05, 1e-15);
  EXPECT_EQ(combined_uncertainty_dB(std::nullopt, std::nullopt, 0), 0);
}

TEST(Uncertainty, TheDriftIsTheChangeBetweenTheLastTwoWindows) {
  const DamperScene s = random_bed();
  UncertaintyInputs in{1e-7, 1e-7, 0.15, {-107.59, -107.33, -107.42}, 0.0435, false};
  const Uncertainty u = estimate_uncertainty(s, in);
  ASSERT_TRUE(u.drift_dB.has_value());
  EXPECT_NEAR(*u.drift_dB, 0.09, 1e-12) << "|-107.42 - (-107.33)|, the last two windows only";
  EXPECT_EQ(u.drift_window_s, 0.0435);
  in.window_levels_dB = {-107.4};
  EXPECT_FALSE(estimate_uncertainty(s, in).drift_dB.has_value()) << "one level: no drift";
}

// The setting term: the finest-promising table row the run is at least as fine as, less the
// reference's seed scatter, over sqrt(3).
TEST(Uncertainty, TheSettingTermIsTheFinestMeasuredRowTheRunIsAtLeastAsFineAs) {
  const DamperScene s = random_bed();
  const double seed = reference_seed_scatter_dB();
  const auto row_error = [](const std::string& name) {
    for (const MeasuredSetting& m : measured_settings()) {
      if (m.name == name) return m.error_dB;
    }
    throw std::runtime_error("no row " + name);
  };
  // At the automatic step for 0.15 s: rows of 1 x auto and <= 0.15 s qualify; of them the
  // 0.15 s row promises least.
  UncertaintyInputs in{2e-7, 2e-7, 0.15, {}, 0, false};
  Uncertainty u = estimate_uncertainty(s, in);
  ASSERT_TRUE(u.setting_dB.has_value());
  EXPECT_NEAR(*u.setting_dB, (row_error("dt 1 x auto, 0.15 s") - seed) / std::sqrt(3.0), 1e-12);
  EXPECT_NE(u.setting.find("dt 1 x auto, 0.15 s"), std::string::npos) << u.setting;
  // A quarter of the step for 0.15 s: every 0.15 s row and the shorter ones qualify; the
  // finest-promising among them is the one chosen.
  in.time_step_s = 0.25 * 2e-7;
  u = estimate_uncertainty(s, in);
  double best = 1e9;
  for (const MeasuredSetting& m : measured_settings()) {
    if (m.youngs_modulus_factor == 1 && m.duration_s <= 0.15 + 1e-12 && m.bed == StudyBed::quick)
      best = std::min(best, m.error_dB);
  }
  EXPECT_NEAR(*u.setting_dB, (best - seed) / std::sqrt(3.0), 1e-12);
  // Twice the automatic step: coarser than every row.
  in.time_step_s = 2 * 2e-7;
  u = estimate_uncertainty(s, in);
  EXPECT_FALSE(u.setting_dB.has_value());
  EXPECT_TRUE(u.setting.empty());
  // Shorter than the shortest row.
  in.time_step_s = 2e-7;
  in.excitation_s = 0.03;
  EXPECT_FALSE(estimate_uncertainty(s, in).setting_dB.has_value());
}

TEST(Uncertainty, TheSeedTermIsTheStudiesFigureForTheKindOfBed) {
  const UncertaintyInputs in{2e-7, 2e-7, 0.15, {}, 0, false};
  DamperScene s = random_bed();
  Uncertainty u = estimate_uncertainty(s, in);
  EXPECT_EQ(u.seed_scatter_dB, 0.028) << "the quick study's five random packings of 6 mm lead";
  EXPECT_NE(u.seed_scatter_source.find("01-reference.json"), std::string::npos);
  s.granules.packing = PackingMethod::poured;
  s.granules.diameter_m = 3e-3;
  u = estimate_uncertainty(s, in);
  EXPECT_EQ(u.seed_scatter_dB, 0.010) << "the paper study's five pours of 3 mm lead";
  s.granules.packing = PackingMethod::lattice;
  u = estimate_uncertainty(s, in);
  EXPECT_EQ(u.seed_scatter_dB, 0) << "a lattice does not depend on the seed";
  EXPECT_NE(u.seed_scatter_source.find("lattice"), std::string::npos);
}

// No granules: the closed form, exact, no warning.
TEST(Uncertainty, TheClosedFormHasNoErrorBarAndNoWarning) {
  DamperScene s = small_damper(0);
  const DamperResult r = run_damper(s);
  ASSERT_TRUE(r.closed_form);
  ASSERT_TRUE(r.uncertainty.has_value());
  EXPECT_EQ(r.uncertainty->damping_effect_dB, 0);
  EXPECT_TRUE(r.stats.warnings.empty());
}

// A real run that is too short to settle: its result carries u with a measured drift, the
// same u for the transmissibility, and the warnings a user must see, in result.json too.
TEST(Uncertainty, AShortRealRunCarriesItsErrorBarAndItsWarnings) {
  DamperScene s = random_bed();
  s.numerics.duration_s = 0.06;  // 13.8 cycles: two windows of 5 cycles
  s.numerics.accuracy_dB.reset();
  const DamperResult r = run_damper(s);
  ASSERT_TRUE(r.uncertainty.has_value());
  const Uncertainty& u = *r.uncertainty;
  ASSERT_TRUE(u.drift_dB.has_value());
  EXPECT_FALSE(u.drift_over_halves) << "two windows of 5 cycles fit in 13.8";
  EXPECT_NEAR(u.damping_effect_dB,
              combined_uncertainty_dB(u.drift_dB, u.setting_dB, u.seed_scatter_dB), 1e-15);
  EXPECT_EQ(u.transmissibility_dB, u.damping_effect_dB) << "T = bare (closed form) - D";
  EXPECT_GT(u.damping_effect_dB, 0);
  if (!r.steady_state_reached) {
    EXPECT_TRUE(any_warning_with(r.stats.warnings, "steady state not reached"));
  }
  const nlohmann::json j = io::result_to_json(r);
  EXPECT_EQ(j.at("damping_effect_uncertainty_dB").get<double>(), u.damping_effect_dB);
  EXPECT_EQ(j.at("uncertainty").at("drift_dB").get<double>(), *u.drift_dB);
  EXPECT_EQ(j.at("warnings").size(), r.stats.warnings.size());
}

// Fewer than two windows: the excitation's two halves stand in, and the result says so.
TEST(Uncertainty, ARunShorterThanTwoWindowsMeasuresItsDriftOverItsHalves) {
  DamperScene s = random_bed();
  s.numerics.duration_s = 0.06;
  s.numerics.steady_state_cycles = 10;  // 13.8 cycles: one window of 10
  const DamperResult r = run_damper(s);
  ASSERT_TRUE(r.uncertainty.has_value());
  ASSERT_TRUE(r.uncertainty->drift_dB.has_value());
  EXPECT_TRUE(r.uncertainty->drift_over_halves);
  // Half the excitation's samples each: 0.03 s to within one sample (1/40 of a cycle).
  EXPECT_NEAR(r.uncertainty->drift_window_s, 0.03, 1.0 / 230 / 40 + 1e-12);
  EXPECT_TRUE(any_warning_with(r.stats.warnings, "two halves of its excitation"));
}

// An error bar wider than the target the scene set is said beside the number.
TEST(Uncertainty, AnErrorBarWiderThanTheTargetIsAWarning) {
  DamperScene s = random_bed();
  s.numerics.duration_s = 0.06;
  s.numerics.accuracy_dB = 0.3;  // kept on the scene; this run's settings stay its own
  const DamperResult r = run_damper(s);
  ASSERT_TRUE(r.uncertainty.has_value());
  const bool wider = 2 * r.uncertainty->damping_effect_dB > 0.3;
  EXPECT_EQ(any_warning_with(r.stats.warnings, "wider than numerics.accuracy_dB"), wider)
      << "2u = " << 2 * r.uncertainty->damping_effect_dB;
  s.numerics.accuracy_dB = 1e-6;  // every error bar is wider than that
  const DamperResult tight = run_damper(s);
  EXPECT_TRUE(any_warning_with(tight.stats.warnings, "wider than numerics.accuracy_dB"));
}

}  // namespace
}  // namespace granudamp
