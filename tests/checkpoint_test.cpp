// Checkpoints of a damper run (engine/checkpoint.hpp): a run stopped at a checkpoint and
// resumed from it ends with the result of the run never stopped, bit for bit, without
// running the steps before the checkpoint again; a checkpoint that fails its checks is
// dropped and the run goes from its first step.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "engine/error.hpp"
#include "engine/io/result_json.hpp"
#include "engine/simulate.hpp"
#include "test_scenes.hpp"

namespace granudamp {
namespace {

// A small bed that settles and is excited for some ten thousand steps each. The lattice
// starts with gaps: the granules fall for the first 20 ms or so before they touch.
DamperScene scene() {
  DamperScene s = testing::small_damper(40);
  s.numerics.settle_max_s = 0.06;
  s.numerics.duration_s = 0.03;
  s.output.sample_interval_s = 1e-4;
  return s;
}

// The result with what measures this process rather than the run taken out: wall time,
// its rate, and the step a resume started from. Numbers print with 17 significant digits,
// so equal text is equal bits.
std::string physics(const DamperResult& r) {
  nlohmann::json j = io::result_to_json(r);
  for (const char* wall : {"wall_time_s", "particle_steps_per_s", "resumed_at_step"})
    j.erase(wall);
  nlohmann::json series = nlohmann::json::array();
  for (const SeriesSample& x : r.series)
    series.push_back({x.t_s, x.z1_m, x.z2_m, x.floor_force_N, x.ceiling_force_N, x.wall_force_N});
  j["series"] = series;
  return j.dump();
}

struct Stopped {
  std::string blob;
  CheckpointInfo info;
};

// Runs `s` with a checkpoint wanted at every poll and stops it (as a cancelled worker is)
// after the `nth` checkpoint of `phase`; returns that one.
Stopped run_until_checkpoint(const DamperScene& s, const std::string& identity,
                             std::string_view phase, int nth, int threads = 0) {
  std::atomic<bool> cancel{false};
  Stopped stopped;
  int seen = 0;
  CheckpointOptions c;
  c.identity = identity;
  c.due = [](bool) { return true; };
  c.write = [&](const std::string& blob, const CheckpointInfo& info) {
    if (info.phase != phase || ++seen != nth) return;
    stopped = {blob, info};
    cancel = true;  // RunClock::tick sees it 256 steps on
  };
  RunOptions options;
  options.cancel = &cancel;
  options.checkpoint = &c;
  options.threads = threads;
  EXPECT_THROW(run_damper(s, options), Cancelled);
  return stopped;
}

DamperResult resume(const DamperScene& s, const std::string& identity, const std::string& blob,
                    std::vector<std::string>* dropped = nullptr, int threads = 0) {
  CheckpointOptions c;
  c.identity = identity;
  c.resume = blob;
  c.on_dropped = [&](const std::string& why) {
    if (dropped != nullptr) dropped->push_back(why);
  };
  RunOptions options;
  options.checkpoint = &c;
  options.threads = threads;
  return run_damper(s, options);
}

TEST(Checkpoint, ResumedMidExcitationGivesTheUninterruptedResultBitForBit) {
  const DamperScene s = scene();
  const DamperResult whole = run_damper(s);
  const Stopped stopped = run_until_checkpoint(s, "job-a", "excite", 5);
  ASSERT_EQ(stopped.info.phase, "excite");
  ASSERT_GT(stopped.info.step, whole.settle.steps) << "written after settling";
  const DamperResult resumed = resume(s, "job-a", stopped.blob);
  EXPECT_EQ(physics(resumed), physics(whole));
  // The resumed run began where the checkpoint was: the steps before it were not run
  // again (the step count is the whole run's, from the state it restored).
  EXPECT_EQ(resumed.stats.resumed_at_step, stopped.info.step);
  EXPECT_EQ(resumed.stats.steps, whole.stats.steps);
  EXPECT_EQ(whole.stats.resumed_at_step, 0);
}

TEST(Checkpoint, ResumedMidSettlingGivesTheUninterruptedResultBitForBit) {
  const DamperScene s = scene();
  const DamperResult whole = run_damper(s);
  // Two thirds through settling: the bed has landed and rests on its contacts (a
  // checkpoint of granules still falling would not show whether forces and histories come
  // back).
  const int two_thirds = static_cast<int>(whole.settle.steps * 2 / 3 / 256);
  const Stopped stopped = run_until_checkpoint(s, "job-a", "settle", two_thirds);
  ASSERT_EQ(stopped.info.phase, "settle");
  ASSERT_GT(stopped.info.step, whole.settle.steps / 2);
  ASSERT_LT(stopped.info.step, whole.settle.steps) << "written before settling ended";
  const DamperResult resumed = resume(s, "job-a", stopped.blob);
  EXPECT_EQ(physics(resumed), physics(whole));
  EXPECT_EQ(resumed.stats.resumed_at_step, stopped.info.step);
}

TEST(Checkpoint, ResumedMidPressGivesTheUninterruptedBedBitForBit) {
  // A pressed bed (docs/model.md "A pressed bed") stopped while its end cap is being
  // pressed in: the cap's position and the servo's state come back with the granules.
  DamperScene s;
  s.link.damping_Ns_per_m = 2676.485;
  s.link.length_m = 0.01;
  s.excitation.frequency_Hz = 230;
  s.excitation.acceleration_m_s2 = 1.0;
  s.granules.fill_ratio = 1.0;
  s.granules.packing = PackingMethod::pressed;
  s.granules.end_cap_preload_N = 5.0;
  s.granules.diameter_m = 3e-3;
  s.granules.material = testing::lead(0.04, 0.3);
  s.numerics.time_step_s = 2e-7;
  s.numerics.settle_max_s = 0.03;
  const SettledBed whole = settle_damper(s);
  ASSERT_TRUE(whole.settle.end_cap_held);
  const Stopped stopped = run_until_checkpoint(s, "job-p", "settle", 20);
  ASSERT_EQ(stopped.info.phase, "settle");
  ASSERT_GT(stopped.info.step, 0);
  CheckpointOptions c;
  c.identity = "job-p";
  c.resume = stopped.blob;
  RunOptions options;
  options.checkpoint = &c;
  const SettledBed resumed = settle_damper(s, options);
  EXPECT_EQ(resumed.resumed_at_step, stopped.info.step);
  ASSERT_EQ(resumed.position_m.size(), whole.position_m.size());
  for (std::size_t i = 0; i < whole.position_m.size(); ++i) {
    ASSERT_EQ(resumed.position_m[i], whole.position_m[i]) << "granule " << i;
  }
  EXPECT_EQ(resumed.settle.ceiling_z_m, whole.settle.ceiling_z_m);
  EXPECT_EQ(resumed.settle.ceiling_force_N, whole.settle.ceiling_force_N);
}

TEST(Checkpoint, ResumedTwiceFromSuccessiveCheckpointsStillGivesTheSameResult) {
  const DamperScene s = scene();
  const DamperResult whole = run_damper(s);
  const Stopped first = run_until_checkpoint(s, "job-a", "settle",
                                             static_cast<int>(whole.settle.steps * 2 / 3 / 256));
  // Stopped again after resuming: the second checkpoint is written by a resumed run.
  std::atomic<bool> cancel{false};
  std::optional<Stopped> second;
  CheckpointOptions c;
  c.identity = "job-a";
  c.resume = first.blob;
  c.due = [](bool) { return true; };
  c.write = [&](const std::string& blob, const CheckpointInfo& info) {
    if (info.phase == "excite" && !second) {
      second = Stopped{blob, info};
      cancel = true;
    }
  };
  RunOptions options;
  options.cancel = &cancel;
  options.checkpoint = &c;
  EXPECT_THROW(run_damper(s, options), Cancelled);
  ASSERT_TRUE(second);
  EXPECT_EQ(physics(resume(s, "job-a", second->blob)), physics(whole));
}

// The steady-state stop rule (numerics.stop) keeps its windows in the checkpoint: resumed
// after some of them, the run stops where the uninterrupted one stopped.
TEST(Checkpoint, ResumedWithTheStopRuleStopsWhereTheUninterruptedRunStopped) {
  DamperScene s = scene();
  s.numerics.duration_s = 0.2;
  s.numerics.stop = StopRule{0.5, 2, 0.03};  // tolerance_dB, window_cycles, min_duration_s
  const DamperResult whole = run_damper(s);
  ASSERT_EQ(whole.stop.reason, "steady") << "the rule must stop this run for the test to test it";
  // Three quarters of the way to the stop: windows have been added, the stop is to come.
  const double excite_steps_to_stop = whole.stop.time_s / whole.stats.time_step_s;
  const int nth = static_cast<int>(0.75 * excite_steps_to_stop / 256);
  ASSERT_GT(nth * 256 * whole.stats.time_step_s, 0.5 * whole.stop.time_s);
  const Stopped stopped = run_until_checkpoint(s, "job-a", "excite", nth);
  ASSERT_EQ(stopped.info.phase, "excite");
  const DamperResult resumed = resume(s, "job-a", stopped.blob);
  EXPECT_EQ(resumed.stop.reason, "steady");
  EXPECT_EQ(resumed.stop.time_s, whole.stop.time_s);
  EXPECT_EQ(physics(resumed), physics(whole));
  EXPECT_EQ(resumed.stats.resumed_at_step, stopped.info.step);
}

// 1008 granules of 6 mm stacked in touching layers of 24 from the floor up (a square grid
// 6.5 mm apart in the 40 mm tube, each granule moved off it by up to 0.2 mm so that the
// contacts are oblique: in a perfect lattice each force component is a sum of at most two
// terms, which no order of addition rounds otherwise). Every granule has contacts from
// the first step, across the force loop's thread blocks too (they split the bed along
// the tube). 460 Hz: two cycles (the measurement window) in 6 ms.
DamperScene stacked_bed(const std::string& packing_file) {
  std::ofstream out(packing_file);
  const double r = 3e-3, pitch = 2 * r * (1 - 1e-4);
  const double grid[] = {-16.25e-3, -9.75e-3, -3.25e-3, 3.25e-3, 9.75e-3, 16.25e-3};
  int n = 0;
  for (int layer = 0; layer < 42; ++layer) {
    for (const double x : grid) {
      for (const double y : grid) {
        if (x * x + y * y > (20e-3 - r - 0.3e-3) * (20e-3 - r - 0.3e-3)) continue;
        ++n;
        out << x + 0.2e-3 * std::sin(1.7 * n) << ' ' << y + 0.2e-3 * std::cos(2.3 * n) << ' '
            << r + layer * pitch << ' ' << r << '\n';
      }
    }
  }
  DamperScene s = testing::small_damper(0);
  s.granules.count.reset();
  s.granules.packing_file = packing_file;
  s.link.length_m = 0.26;
  s.excitation.frequency_Hz = 460;
  s.excitation.acceleration_m_s2 = 20;
  s.numerics.settle_max_s = 0.002;
  s.numerics.duration_s = 0.006;
  s.numerics.steady_state_cycles = 2;
  return s;
}

// Another thread count: a checkpoint of a one-thread run resumed with two. The state it
// continues from is the same, but from there the force loop adds the contacts that reach
// across its two thread blocks in another order (each block's overflow after its own
// pairs, engine/world.cpp), so the sums can round otherwise and the bed's chaos grow the
// difference: the result is then that of a run that changed its thread count halfway,
// which a fresh two-thread run bounds. More than 1000 granules: the engine gives a damper
// one thread per 500 (docs/numerics.md "Threads and reproducibility"), so two are two.
// Tolerance 0.01 dB on the transmissibility: a third of the seed-to-seed scatter of the
// paper scene (0.028 dB, docs/accuracy.md), a difference no study here could see.
TEST(Checkpoint, ResumedWithAnotherThreadCountDiffersOnlyAsFreshRunsWithThoseCountsDo) {
  const DamperScene s = stacked_bed(::testing::TempDir() + "/stacked-1008.csv");
  RunOptions one, two;
  one.threads = 1;
  two.threads = 2;
  const DamperResult whole_one = run_damper(s, one);
  ASSERT_EQ(whole_one.stats.threads, 1);
  const DamperResult whole_two = run_damper(s, two);
  ASSERT_EQ(whole_two.stats.threads, 2) << "the bed must be large enough for two threads";
  // Halfway through the excitation.
  const long excite_steps = whole_one.stats.steps - whole_one.settle.steps;
  const Stopped stopped =
      run_until_checkpoint(s, "job-a", "excite", static_cast<int>(excite_steps / 2 / 256), 1);
  ASSERT_EQ(stopped.info.phase, "excite");
  const DamperResult resumed = resume(s, "job-a", stopped.blob, nullptr, 2);
  EXPECT_EQ(resumed.stats.threads, 2);
  EXPECT_EQ(resumed.stats.resumed_at_step, stopped.info.step);
  EXPECT_EQ(resumed.stats.steps, whole_one.stats.steps) << "the same steps: the same time step";
  const double fresh_dB = std::abs(whole_two.transmissibility_dB - whole_one.transmissibility_dB);
  const double resumed_dB = std::abs(resumed.transmissibility_dB - whole_one.transmissibility_dB);
  const double fresh_J =
      std::abs(whole_two.energy.dissipated_normal_J / whole_one.energy.dissipated_normal_J - 1);
  const double resumed_J =
      std::abs(resumed.energy.dissipated_normal_J / whole_one.energy.dissipated_normal_J - 1);
  char said[160];
  std::snprintf(said, sizeof said,
                "transmissibility %.3e dB fresh, %.3e dB resumed; normal dissipation %.3e "
                "fresh, %.3e resumed (relative)",
                fresh_dB, resumed_dB, fresh_J, resumed_J);
  RecordProperty("two_threads_against_one", said);
  EXPECT_LE(resumed_dB, 0.01);
  EXPECT_LE(fresh_dB, 0.01);
}

TEST(Checkpoint, WrittenWhenCancellingIsAskedForWithTheFlagRaised) {
  const DamperScene s = scene();
  std::atomic<bool> cancel{false};
  std::vector<bool> asked;
  int polls = 0;
  CheckpointOptions c;
  c.identity = "job-a";
  c.due = [&](bool cancelling) {
    asked.push_back(cancelling);
    if (++polls == 4) cancel = true;  // as a SIGTERM handler would, between two ticks
    return cancelling;
  };
  std::vector<CheckpointInfo> written;
  c.write = [&](const std::string&, const CheckpointInfo& info) { written.push_back(info); };
  RunOptions options;
  options.cancel = &cancel;
  options.checkpoint = &c;
  EXPECT_THROW(run_damper(s, options), Cancelled);
  ASSERT_EQ(asked.size(), 5u);
  EXPECT_EQ(asked.back(), true);
  ASSERT_EQ(written.size(), 1u) << "one checkpoint, at the stop";
  EXPECT_EQ(written[0].step, 4 * 256 + 1) << "settling polls at k = 0, 256, ...: step k + 1";
}

// A changed byte anywhere, a cut, another identity: each is caught, said, and the run
// goes from the start to the uninterrupted result.
TEST(Checkpoint, DamagedOrForeignCheckpointIsDroppedAndTheRunStartsOver) {
  const DamperScene s = scene();
  const DamperResult whole = run_damper(s);
  const Stopped stopped = run_until_checkpoint(s, "job-a", "excite", 1);
  ASSERT_GT(stopped.blob.size(), 1000u);
  struct Case {
    std::string name, blob, identity, reason;
  };
  std::string flipped_payload = stopped.blob, flipped_header = stopped.blob;
  flipped_payload[flipped_payload.size() / 2] ^= 0x01;
  flipped_header[30] ^= 0x40;
  const std::vector<Case> cases = {
      {"a byte of the payload changed", flipped_payload, "job-a", "checksum"},
      {"a byte of the header changed", flipped_header, "job-a", "checksum"},
      {"truncated", stopped.blob.substr(0, stopped.blob.size() - 100), "job-a", "truncated"},
      {"cut in its magic", stopped.blob.substr(0, 10), "job-a", "another format"},
      {"another job's", stopped.blob, "job-b", "another job"},
  };
  for (const Case& k : cases) {
    std::vector<std::string> dropped;
    const DamperResult r = resume(s, k.identity, k.blob, &dropped);
    ASSERT_EQ(dropped.size(), 1u) << k.name;
    EXPECT_NE(dropped[0].find(k.reason), std::string::npos) << k.name << ": " << dropped[0];
    EXPECT_EQ(r.stats.resumed_at_step, 0) << k.name;
    EXPECT_EQ(physics(r), physics(whole)) << k.name;
  }
  EXPECT_THROW(read_checkpoint_info(flipped_payload, "job-a"), Error);
  EXPECT_EQ(read_checkpoint_info(stopped.blob, "job-a").step, stopped.info.step);
}

}  // namespace
}  // namespace granudamp
