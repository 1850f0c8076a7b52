// The steady-state stop rule, numerics.stop (docs/numerics.md "Stopping at a steady
// state"): the rule on constructed level series with known answers, then whole runs.
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <nlohmann/json.hpp>

#include "engine/error.hpp"
#include "engine/io/result_json.hpp"
#include "engine/io/scene_json.hpp"
#include "engine/simulate.hpp"
#include "engine/steady_stop.hpp"
#include "test_scenes.hpp"

using namespace granudamp;
using granudamp::testing::small_damper;

namespace {

StopRule rule(double tolerance_dB, double min_duration_s) {
  StopRule r;
  r.tolerance_dB = tolerance_dB;
  r.min_duration_s = min_duration_s;
  return r;
}

// Feeds level(t) at window ends k * window_s until the rule stops; returns the time, or -1.
template <class Level>
double first_stop_s(SteadyStop& stop, double window_s, double duration_s, Level level) {
  for (int k = 1; k * window_s <= duration_s + 1e-12; ++k) {
    if (stop.add_window(k * window_s, level(k * window_s))) return k * window_s;
  }
  return -1;
}

}  // namespace

// A constant level stops at the first window that has both three windows and
// min_duration_s behind it, never before.
TEST(SteadyStop, ConstantLevelStopsAtTheMinimumDuration) {
  SteadyStop stop(rule(0.05, 0.1), 0.5);
  // Windows of 0.02 s: three windows at 0.06 s, the minimum at 0.1 s (the fifth window).
  EXPECT_DOUBLE_EQ(first_stop_s(stop, 0.02, 0.5, [](double) { return -100.0; }), 0.1);
  EXPECT_DOUBLE_EQ(stop.projected_change_dB(), 0.0);
}

// A creep slower per window than the tolerance: three windows agree (0.02 dB apart at
// 0.01 dB a window) but the slope, 0.5 dB/s, carried on to the end of the run is more
// than the tolerance until less than 0.09 s is left: it stops where 0.5 dB/s x (0.5 s - t)
// first falls below 0.045 dB, t > 0.41 s, so at the window ending at 0.42 s.
TEST(SteadyStop, ACreepStopsOnlyWhenItsProjectionFitsTheTolerance) {
  SteadyStop stop(rule(0.045, 0.1), 0.5);
  const double t = first_stop_s(stop, 0.02, 0.5, [](double t_s) { return 0.5 * t_s; });
  EXPECT_NEAR(t, 0.42, 1e-12);
  EXPECT_NEAR(stop.projected_change_dB(), 0.5 * (0.5 - 0.42), 1e-9);
}

// A level that approaches its limit as L(t) = -2 exp(-t / tau): the rule may stop only
// where the change still to come, 2 exp(-t/tau) - 2 exp(-T/tau), is below the tolerance
// (the projection bounds an exponential's rest from above), and it does stop once the
// windows agree: closed form in both directions.
TEST(SteadyStop, AnExponentialApproachStopsWithinTheToleranceOfItsEnd) {
  const double tau_s = 0.05, duration_s = 0.5, tolerance_dB = 0.05, window_s = 0.02;
  auto level = [&](double t_s) { return -2 * std::exp(-t_s / tau_s); };
  SteadyStop stop(rule(tolerance_dB, 0.0), duration_s);
  const double t = first_stop_s(stop, window_s, duration_s, level);
  ASSERT_GT(t, 0) << "an exponential settles well within the run";
  EXPECT_LT(t, duration_s - 0.1);
  EXPECT_LT(std::abs(level(duration_s) - level(t)), tolerance_dB);
  // Safe at every window, not only the first stop: wherever more than the tolerance is
  // still to come, the rule says go on.
  SteadyStop again(rule(tolerance_dB, 0.0), duration_s);
  for (int k = 1; k * window_s <= duration_s + 1e-12; ++k) {
    const double at = k * window_s;
    const bool stops = again.add_window(at, level(at));
    if (std::abs(level(duration_s) - level(at)) >= tolerance_dB) {
      EXPECT_FALSE(stops) << at;
    }
  }
}

// The scene field: read, written back in canonical form (so part of the job's identity),
// absent by default, and refused on a particle scene.
TEST(SteadyStop, SceneFieldRoundTripsAndIsPartOfTheIdentity) {
  DamperScene s = small_damper(60);
  const std::string without = io::canonical_scene_json(s);
  EXPECT_EQ(without.find("\"stop\""), std::string::npos) << "absent unless asked for";
  s.numerics.stop = rule(0.02, 0.03);
  s.numerics.stop->window_cycles = 7;
  const std::string with = io::canonical_scene_json(s);
  EXPECT_NE(with, without);
  const nlohmann::json j = nlohmann::json::parse(with);
  EXPECT_EQ(j["numerics"]["stop"],
            (nlohmann::json{{"rule", "steady"}, {"tolerance_dB", 0.02}, {"window_cycles", 7},
                            {"min_duration_s", 0.03}}));
  const auto back = std::get<DamperScene>(io::parse_scene(with));
  ASSERT_TRUE(back.numerics.stop);
  EXPECT_EQ(back.numerics.stop->window_cycles, 7);
  EXPECT_EQ(io::canonical_scene_json(back), with);
}

TEST(SteadyStop, BadRuleIsRefusedWithItsPointer) {
  DamperScene s = small_damper(60);
  nlohmann::json j = nlohmann::json::parse(io::canonical_scene_json(s));
  j["numerics"]["stop"] = {{"rule", "plateau"}};
  try {
    io::parse_scene(j.dump());
    FAIL() << "an unknown rule must be refused";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/numerics/stop/rule");
    EXPECT_NE(std::string(e.what()).find("steady"), std::string::npos) << e.what();
  }
  j["numerics"]["stop"] = {{"rule", "steady"}, {"tolerance_dB", -1}};
  try {
    io::parse_scene(j.dump());
    FAIL() << "a negative tolerance must be refused";
  } catch (const Error& e) {
    EXPECT_EQ(e.pointer(), "/numerics/stop/tolerance_dB");
  }
}

// Whole runs, on the bare link by the DEM path (its answer is a closed form):
// the calibrated link's transient decays with time constant 2 m0 / c = 13 ms, so the rule
// stops it early, with its answer within the tolerance of the full run and of the closed
// form; a link damped fifty times less (time constant 0.67 s) is still ringing up at the
// end and runs the full duration.
TEST(SteadyStop, ASteadyRunStopsEarlyAndADriftingOneRunsToTheEnd) {
  RunOptions options;
  options.force_dem_without_granules = true;
  options.threads = 1;
  DamperScene s = small_damper(0);
  s.numerics.duration_s = 0.3;
  s.numerics.time_step_s = 1e-6;
  s.numerics.steady_state_cycles = 20;
  const DamperResult full = run_damper(s, options);
  EXPECT_EQ(full.stop.reason, "duration");
  EXPECT_DOUBLE_EQ(full.stop.time_s, 0.3);

  s.numerics.stop = rule(0.05, 0.05);
  const DamperResult stopped = run_damper(s, options);
  EXPECT_EQ(stopped.stop.reason, "steady");
  // The transient is down to 6e-4 of itself by 0.1 s, but the trend's baseline, the
  // second half of the time so far, still holds the 43 ms window that ended near 0.09 s
  // (0.35 dB of transient in it) until after 0.18 s: measured, the stop is at 0.217 s.
  EXPECT_LT(stopped.stop.time_s, 0.25);
  EXPECT_GE(stopped.stop.time_s, 0.05);
  EXPECT_LT(stopped.stats.steps, full.stats.steps);
  EXPECT_NEAR(static_cast<double>(stopped.stats.steps) * 1e-6, stopped.stop.time_s, 2e-6);
  EXPECT_NEAR(stopped.transmissibility_dB, full.transmissibility_dB, 0.05);
  EXPECT_NEAR(stopped.transmissibility_dB, bare_transmissibility_dB(s.link, 230), 0.05);
  const nlohmann::json j = io::result_to_json(stopped);
  EXPECT_EQ(j["stop"]["reason"], "steady");
  EXPECT_DOUBLE_EQ(j["stop"]["time_s"].get<double>(), stopped.stop.time_s);

  s.link.damping_Ns_per_m /= 50;
  const DamperResult drifting = run_damper(s, options);
  EXPECT_EQ(drifting.stop.reason, "duration");
  EXPECT_EQ(drifting.stats.steps, full.stats.steps);
}

// With granules: the 60-granule bed at 5 m/s^2. Whether and when it stops is the rule's
// to say; what is asserted is the promise: a run that stopped answers within the
// tolerance of the same scene run to its end (bit-identical trajectory up to the stop).
TEST(SteadyStop, AStoppedGranularRunAnswersWithinTheToleranceOfTheFullRun) {
  RunOptions options;
  options.threads = 1;
  DamperScene s = small_damper(60, 5.0);
  s.numerics.duration_s = 0.25;
  const DamperResult full = run_damper(s, options);
  s.numerics.stop = rule(0.05, 0.05);
  const DamperResult stopped = run_damper(s, options);
  ASSERT_EQ(stopped.stop.reason, "steady") << "this bed is steady well before 0.25 s";
  EXPECT_LT(stopped.stop.time_s, 0.25);
  EXPECT_NEAR(stopped.damping_effect_dB, full.damping_effect_dB, 0.05);
}
