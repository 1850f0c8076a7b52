// The local worker pool (sweeper/scheduling/scheduler.hpp) on real SQLite files: jobs run once and
// their outputs land in the store, results are reused across sweeps, a failed job keeps
// its error without stopping the sweep, cancelling stops running jobs within a second,
// a stop request puts them back in the queue, and settled beds are shared.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <future>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "description_fixtures.hpp"
#include "engine/byte_codec.hpp"
#include "engine/error.hpp"
#include "engine/io/result_json.hpp"
#include "engine/io/scene_json.hpp"
#include "engine/simulate.hpp"
#include "results/store.hpp"
#include "sweeper/scheduling/job_runner.hpp"
#include "sweeper/sweeps/result_tables.hpp"
#include "sweeper/scheduling/scheduler.hpp"
#include "sweeper/sweeps/settled_beds.hpp"
#include "sweeper/scheduling/slurm_scheduler.hpp"
#include "sweeper/sweeps/sweep.hpp"
#include "temp_dir_fixture.hpp"

namespace granudamp::sweeper {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

const fs::path kQuick = fs::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes" / "quick.json";

// A fresh directory for one test's database.
class SchedulerTest : public granudamp::testing::TempDirTest {
 protected:
  SchedulerTest() : TempDirTest("granudamp_sweep_scheduler_", "sweeps.sqlite") {}

  // Queues `description` and returns the sweep id.
  std::int64_t queue(const json& description) {
    const Sweep sweep = parse_sweep(description.dump(), dir_, "test sweep");
    std::vector<results::NewJob> records;
    for (Job& job : expand(sweep)) records.push_back(std::move(job.record));
    results::Store store(db_);
    return store.queue().create_sweep(sweep.name, sweep.description_json, records);
  }

  RunEnd run(std::int64_t sweep_id, RunSettings settings = {}) {
    LocalScheduler scheduler;
    return scheduler.run(db_, sweep_id, settings, {});
  }

};

using granudamp::testing::zero_granule_sweep;

// Four granules of the quick scene, for `duration_s` of excitation (~0.6 s of wall time
// per 0.01 s simulated on one core).
json tiny_dem_sweep(const std::string& name, double duration_s, json axes) {
  return {{"name", name},
          {"scene", kQuick.string()},
          {"set", granudamp::testing::tiny_dem_set(duration_s)},
          {"axes", std::move(axes)}};
}

double scalar(const std::string& result_json, const char* name) {
  return json::parse(result_json).at(name).get<double>();
}

TEST_F(SchedulerTest, EveryJobRunsOnceAndItsResultIsStored) {
  const std::vector<double> frequencies = {80, 120, 230, 315};
  const std::int64_t id = queue(zero_granule_sweep("closed form", frequencies));
  RunSettings settings;
  settings.workers = 2;
  EXPECT_EQ(run(id, settings), RunEnd::finished);
  results::Store store(db_);
  const results::SweepCounts counts = store.queue().counts(id);
  EXPECT_EQ(counts.succeeded, 4);
  EXPECT_EQ(counts.total(), 4);
  const std::vector<results::JobRecord> jobs = store.queue().jobs(id);
  ASSERT_EQ(jobs.size(), 4u);
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    EXPECT_EQ(jobs[i].attempts, 1) << "job " << i;
    const std::optional<std::string> result = store.results().result_json(jobs[i].job_id);
    ASSERT_TRUE(result);
    // The closed form (docs/model.md "Link dynamics"), computed by the engine directly.
    EXPECT_EQ(scalar(*result, "transmissibility_dB"),
              bare_transmissibility_dB(LinkSpec{}, frequencies[i]));
    EXPECT_EQ(scalar(*result, "damping_effect_dB"), 0.0);
  }
}

TEST_F(SchedulerTest, AnIdentityComputedInAnEarlierSweepIsReusedAndMarkedReused) {
  const std::int64_t first = queue(zero_granule_sweep("first", {100, 200}));
  ASSERT_EQ(run(first), RunEnd::finished);
  const std::int64_t second = queue(zero_granule_sweep("second", {200, 300}));
  ASSERT_NE(first, second);
  results::Store store(db_);
  // Reused at queueing time: before anything ran, the overlapping point is done.
  std::vector<results::JobRecord> jobs = store.queue().jobs(second);
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_TRUE(jobs[0].reused);
  EXPECT_EQ(jobs[0].status, results::JobStatus::succeeded);
  EXPECT_EQ(jobs[0].attempts, 0) << "a reused job never runs";
  EXPECT_EQ(jobs[1].status, results::JobStatus::queued);

  ASSERT_EQ(run(second), RunEnd::finished);
  jobs = store.queue().jobs(second);
  EXPECT_EQ(jobs[0].attempts, 0);
  EXPECT_EQ(jobs[1].attempts, 1);
  EXPECT_FALSE(jobs[1].reused);
  EXPECT_EQ(store.results().result_json(jobs[0].job_id),
            store.results().result_json(store.queue().jobs(first)[1].job_id));
  // The results view says so too.
  const Table table = select_columns(store.results().results_table(second),
                                     {"excitation_frequency_Hz", "reused", "status"});
  ASSERT_EQ(table.rows.size(), 2u);
  EXPECT_EQ(table.rows[0][1], results::Cell{std::int64_t{1}});
  EXPECT_EQ(table.rows[1][1], results::Cell{std::int64_t{0}});
}

TEST_F(SchedulerTest, TheSameNameAndDescriptionResumeTheSameSweep) {
  const std::int64_t id = queue(zero_granule_sweep("resumed", {100, 200}));
  ASSERT_EQ(run(id), RunEnd::finished);
  EXPECT_EQ(queue(zero_granule_sweep("resumed", {100, 200})), id);
  results::Store store(db_);
  EXPECT_EQ(store.queue().counts(id).total(), 2) << "no job added twice";
  // Another description under the same name is another sweep (reusing what it can).
  EXPECT_NE(queue(zero_granule_sweep("resumed", {100, 250})), id);
}

TEST_F(SchedulerTest, AFailedJobKeepsItsErrorAndTheOthersStillRun) {
  // 1e-4 s is far above the stability bound of lead granules (~2e-6 s), which the engine
  // refuses when the run starts; without granules there is no bound and the job succeeds.
  json sweep = tiny_dem_sweep("failing", 0.01,
                              {{{"path", "granules.count"}, {"values", {0, 4}}},
                               {{"path", "excitation.frequency_Hz"}, {"values", {100, 200}}}});
  sweep["set"]["numerics.time_step_s"] = 1e-4;
  const std::int64_t id = queue(sweep);
  EXPECT_EQ(run(id), RunEnd::finished);
  results::Store store(db_);
  const std::vector<results::JobRecord> jobs = store.queue().jobs(id);
  ASSERT_EQ(jobs.size(), 4u);
  EXPECT_EQ(jobs[0].status, results::JobStatus::succeeded);
  EXPECT_EQ(jobs[1].status, results::JobStatus::succeeded);
  for (int i : {2, 3}) {
    EXPECT_EQ(jobs[i].status, results::JobStatus::failed) << "job " << i;
    EXPECT_NE(jobs[i].error.find("above the stability bound"), std::string::npos) << jobs[i].error;
    EXPECT_EQ(jobs[i].attempts, 1) << "a failed job is not retried";
  }
}

// Long enough that the engine is mid-run when the test intervenes.
json long_sweep(const std::string& name) {
  return tiny_dem_sweep(name, 5.0,
                        {{{"path", "excitation.acceleration_m_s2"}, {"values", {0.5, 1, 2}}}});
}

// Waits until `n` jobs of the sweep run (and a little more, so the engine is stepping).
void wait_until_running(const std::string& db, std::int64_t id, int n) {
  results::Store store(db);
  const auto deadline = Clock::now() + 30s;
  while (store.queue().counts(id).running < n && Clock::now() < deadline)
    std::this_thread::sleep_for(20ms);
  ASSERT_EQ(store.queue().counts(id).running, n);
  std::this_thread::sleep_for(300ms);
}

TEST_F(SchedulerTest, CancellingTheSweepStopsItsRunningJobsWithinASecond) {
  const std::int64_t id = queue(long_sweep("cancelled"));
  RunSettings settings;
  settings.workers = 2;
  std::future<RunEnd> end = std::async(std::launch::async, [&] { return run(id, settings); });
  wait_until_running(db_, id, 2);
  results::Store store(db_);
  const Clock::time_point cancelled_at = Clock::now();
  store.queue().cancel_sweep(id);
  ASSERT_EQ(end.wait_for(5s), std::future_status::ready);
  const double took_s = std::chrono::duration<double>(Clock::now() - cancelled_at).count();
  EXPECT_EQ(end.get(), RunEnd::cancelled);
  // The bound: heartbeat poll (0.25 s) + the engine's check every few hundred steps.
  EXPECT_LT(took_s, 1.0);
  for (const results::JobRecord& job : store.queue().jobs(id)) {
    EXPECT_EQ(job.status, results::JobStatus::cancelled) << "job " << job.job_id;
    EXPECT_FALSE(store.results().result_json(job.job_id)) << "job " << job.job_id;
  }
}

TEST_F(SchedulerTest, AStopRequestPutsTheRunningJobsBackInTheQueue) {
  const std::int64_t id = queue(long_sweep("stopped"));
  std::atomic<bool> stop{false};
  RunSettings settings;
  settings.workers = 2;
  settings.stop = &stop;
  std::future<RunEnd> end = std::async(std::launch::async, [&] { return run(id, settings); });
  wait_until_running(db_, id, 2);
  const Clock::time_point stopped_at = Clock::now();
  stop = true;
  ASSERT_EQ(end.wait_for(5s), std::future_status::ready);
  EXPECT_EQ(end.get(), RunEnd::stopped);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - stopped_at).count(), 1.0);
  results::Store store(db_);
  const results::SweepCounts counts = store.queue().counts(id);
  EXPECT_EQ(counts.queued, 3);
  EXPECT_EQ(counts.running, 0);
  int attempted = 0;
  for (const results::JobRecord& job : store.queue().jobs(id)) attempted += job.attempts;
  EXPECT_EQ(attempted, 2) << "the two stopped jobs keep their attempt";
}

TEST_F(SchedulerTest, JobsSharingASettleKeyGiveTheResultsOfFreshRuns) {
  const std::int64_t id = queue(tiny_dem_sweep(
      "shared", 0.01, {{{"path", "excitation.acceleration_m_s2"}, {"values", {0.5, 2.0}}}}));
  RunSettings settings;
  settings.workers = 2;
  ASSERT_EQ(run(id, settings), RunEnd::finished);
  results::Store store(db_);
  const std::vector<results::JobRecord> jobs = store.queue().jobs(id);
  ASSERT_EQ(jobs.size(), 2u);
  ASSERT_FALSE(jobs[0].settle_key.empty());
  EXPECT_EQ(jobs[0].settle_key, jobs[1].settle_key);
  EXPECT_TRUE(store.settled_beds().find(jobs[0].settle_key)) << "kept for a later process";
  for (const results::JobRecord& job : jobs) {
    ASSERT_EQ(job.status, results::JobStatus::succeeded) << job.error;
    const Scene scene = io::parse_scene(job.scene_json);
    RunOptions options;
    options.threads = 1;
    const json fresh = io::result_to_json(run_damper(std::get<DamperScene>(scene), options));
    const json shared = json::parse(*store.results().result_json(job.job_id));
    // settle_damper / run_damper_from promise bit-identical results (engine/simulate.hpp).
    for (const char* name :
         {"transmissibility_dB", "link_amplitude_m", "damping_effect_dB", "steps"}) {
      EXPECT_EQ(shared.at(name), fresh.at(name)) << name;
    }
    EXPECT_EQ(shared.at("energy"), fresh.at("energy"));
  }
}

// A job that settles its own bed and resumes from a checkpoint of its excitation reports
// the settling before the checkpoint as done: its first progress is at least settling's
// share of the job (settle_max_s / (settle_max_s + duration_s): 0.06 / 0.14 here), not
// the excitation's own fraction (about 0 just after its start), which it reported before.
TEST_F(SchedulerTest, AJobResumedInItsExcitationCountsItsSettlingAsDone) {
  queue(granudamp::testing::checkpointed_job_sweep(json::parse(std::ifstream(kQuick))));
  const std::optional<results::JobRecord> job = results::Store(db_).queue().job(1);
  ASSERT_TRUE(job);
  const BedSource no_shared_beds = [](const std::string&,
                                      const std::function<SettledBed()>& settle) {
    return std::make_shared<const SettledBed>(settle());
  };
  std::atomic<bool> cancel{false};
  std::string blob;
  JobSettings first;
  first.share_settled_beds = false;
  first.cancel = &cancel;
  first.checkpoint_interval_s = 0;  // at every chance: the first is 256 steps into the excitation
  first.save_checkpoint = [&](const std::string& b, const CheckpointInfo& info) {
    if (info.phase != "excite" || !blob.empty()) return;
    blob = b;
    cancel = true;
  };
  EXPECT_THROW(run_job(*job, no_shared_beds, first), Cancelled);
  ASSERT_FALSE(blob.empty());

  std::vector<double> reported;
  JobSettings again;
  again.share_settled_beds = false;
  again.resume_checkpoint = blob;
  again.on_progress = [&](double fraction) { reported.push_back(fraction); };
  const results::JobOutput output = run_job(*job, no_shared_beds, again);
  ASSERT_FALSE(reported.empty());
  const double share = 0.06 / (0.06 + 0.08);
  EXPECT_GE(reported.front(), share);
  EXPECT_LT(reported.front(), share + 0.05) << "256 steps into the excitation";
  EXPECT_GT(json::parse(output.result_json).value("resumed_at_step", 0L), 0);
}

TEST(SettledBedCache, SettlesEachKeyOnceWhileOthersWaitForIt) {
  const fs::path db =
      fs::temp_directory_path() / ("granudamp_bed_cache_" + std::to_string(getpid()) + ".sqlite");
  fs::remove(db);
  SettledBedCache cache;
  std::atomic<int> settles{0};
  const auto settle = [&] {
    ++settles;
    std::this_thread::sleep_for(100ms);  // long enough for the others to arrive
    SettledBed bed;
    bed.radius_m = {1e-3};
    bed.position_m = bed.velocity_m_s = bed.angular_velocity_rad_s = {Vec3(1, 2, 3)};
    return bed;
  };
  std::vector<std::thread> threads;
  for (int i = 0; i < 4; ++i) {
    threads.emplace_back([&] {
      results::Store store(db.string());
      EXPECT_EQ(cache.get("key", store, settle)->radius_m, std::vector<double>{1e-3});
    });
  }
  for (std::thread& t : threads) t.join();
  EXPECT_EQ(settles.load(), 1);
  EXPECT_EQ(cache.counts().settled, 1);
  EXPECT_EQ(cache.counts().from_memory, 3);
  // A second process (a fresh cache) finds it in the store.
  SettledBedCache other;
  results::Store store(db.string());
  other.get("key", store, settle);
  EXPECT_EQ(settles.load(), 1);
  EXPECT_EQ(other.counts().from_store, 1);
  fs::remove(db);
  fs::remove(db.string() + "-wal");
  fs::remove(db.string() + "-shm");
}

TEST(SettledBedCache, ABedReadsBackBitForBit) {
  SettledBed bed;
  bed.position_m = {Vec3(0.1, -0.2, 1.0 / 3.0), Vec3(1e-300, -0.0, 5e-324)};
  bed.velocity_m_s = {Vec3(1, 2, 3), Vec3(-4, 5, -6)};
  bed.angular_velocity_rad_s = {Vec3(0.5, 0.25, 0.125), Vec3(7, 8, 9)};
  bed.radius_m = {3e-3, 2.9999999999999996e-3};
  bed.settle = {true, 0.0421, true, 1.5e-10, 1e-9, 12345, "lattice"};
  bed.end_time_s = 0.0421;
  bed.steps = 12345;
  bed.wall_time_s = 1.25;
  const SettledBed back = decode_settled_bed(encode_settled_bed(bed));
  EXPECT_EQ(back.position_m, bed.position_m);
  EXPECT_EQ(back.velocity_m_s, bed.velocity_m_s);
  EXPECT_EQ(back.angular_velocity_rad_s, bed.angular_velocity_rad_s);
  EXPECT_EQ(back.radius_m, bed.radius_m);
  EXPECT_EQ(back.settle.source, "lattice");
  EXPECT_EQ(back.settle.steps, 12345);
  EXPECT_EQ(back.settle.kinetic_energy_per_granule_J, 1.5e-10);
  EXPECT_EQ(back.steps, 12345);
  EXPECT_TRUE(std::signbit(back.position_m[1].y())) << "-0.0 kept";
  std::string blob = encode_settled_bed(bed);
  blob.pop_back();
  EXPECT_THROW(decode_settled_bed(blob), Error);
  EXPECT_THROW(decode_settled_bed("not a bed"), Error);
}

// Settled beds carry their contact histories (format 2); a bed stored before that
// (format 1, no histories) still loads, as a bed without them.
TEST(SettledBedCache, ContactHistoriesReadBackAndOldBedsStillLoad) {
  SettledBed bed;
  bed.position_m = {Vec3(0, 0, 0), Vec3(0, 0, 3e-3)};
  bed.velocity_m_s = bed.angular_velocity_rad_s = {Vec3::Zero(), Vec3::Zero()};
  bed.radius_m = {1.5e-3, 1.5e-3};
  bed.contacts = {{0, 1, Vec3(1e-9, -2e-9, 0), 3e-8}, {1, -3, Vec3(0, 0, 5e-10), 1e-8}};
  const SettledBed back = decode_settled_bed(encode_settled_bed(bed));
  ASSERT_EQ(back.contacts.size(), 2u);
  EXPECT_EQ(back.contacts[0].b, 1);
  EXPECT_EQ(back.contacts[1].b, -3);
  EXPECT_EQ(back.contacts[0].tangential_displacement_m, bed.contacts[0].tangential_displacement_m);
  EXPECT_EQ(back.contacts[1].overlap_m, 1e-8);
  // Format 3 carries the bed's measures (the cap's position among them).
  bed.settle.ceiling_z_m = 0.2931;
  bed.settle.solid_fraction = 0.643;
  bed.settle.end_cap_held_at_step = 12345;
  const SettledBed measured = decode_settled_bed(encode_settled_bed(bed));
  EXPECT_EQ(measured.settle.ceiling_z_m, 0.2931);
  EXPECT_EQ(measured.settle.solid_fraction, 0.643);
  EXPECT_EQ(measured.settle.end_cap_held_at_step, 12345);
  // The same bed as formats 2 and 1 wrote it: the version in the header, no measures (a
  // cap at the link's length), and for version 1 no contact section either.
  ByteWriter measures;
  write_bed_measures(measures, bed.settle);
  bed.contacts.clear();
  const std::size_t version_at = std::string("granudamp-settled-bed ").size();
  std::string v2 = encode_settled_bed(bed);
  v2.resize(v2.size() - measures.out.size());
  v2[version_at] = '2';
  const SettledBed loaded_v2 = decode_settled_bed(v2);
  EXPECT_EQ(loaded_v2.settle.ceiling_z_m, 0.0) << "0: at the link's length";
  EXPECT_EQ(loaded_v2.position_m, bed.position_m);
  std::string old = v2;
  old.resize(old.size() - 8);
  old[version_at] = '1';
  const SettledBed loaded = decode_settled_bed(old);
  EXPECT_TRUE(loaded.contacts.empty());
  EXPECT_EQ(loaded.position_m, bed.position_m);
  // A contact naming a granule the bed does not hold is refused.
  bed.contacts = {{0, 7, Vec3::Zero(), 0}};
  EXPECT_THROW(decode_settled_bed(encode_settled_bed(bed)), Error);
}

TEST(ResultTables, EachCellKeepsItsStoreTypeInJsonCsvAndText) {
  using results::Cell;
  Table table;
  table.columns = {"job_id", "status", "damping_effect_dB", "note"};
  table.rows = {{Cell{std::int64_t{1}}, Cell{std::string("succeeded")}, Cell{2.5}, Cell{std::string("a, b")}},
                {Cell{std::int64_t{2}}, Cell{std::string("failed")}, Cell{}, Cell{std::string("say \"x\"")}},
                // A REAL that is whole stays a REAL; a text that reads as a number stays text;
                // 0.1 + 0.2 keeps all 17 digits it needs to read back.
                {Cell{std::int64_t{3}}, Cell{std::string("007")}, Cell{2.0}, Cell{0.1 + 0.2}}};
  const json rows = to_json(table);
  ASSERT_TRUE(rows.is_array());
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[0]["job_id"], 1);
  EXPECT_TRUE(rows[0]["job_id"].is_number_integer());
  EXPECT_EQ(rows[0]["damping_effect_dB"], 2.5);
  EXPECT_TRUE(rows[1]["damping_effect_dB"].is_null());
  EXPECT_EQ(rows[0]["status"], "succeeded");
  EXPECT_TRUE(rows[2]["damping_effect_dB"].is_number_float());
  EXPECT_EQ(rows[2]["status"], "007") << "text is never read as a number";
  EXPECT_EQ(rows[2]["note"].get<double>(), 0.1 + 0.2) << "the same double, bit for bit";
  EXPECT_EQ(to_csv(table),
            "job_id,status,damping_effect_dB,note\r\n1,succeeded,2.5,\"a, b\"\r\n"
            "2,failed,,\"say \"\"x\"\"\"\r\n3,007,2,0.30000000000000004\r\n");
  // The terminal's form: 6 significant digits, integers whole, NULL as "-", a column of
  // numbers right-aligned (damping_effect_dB), one with text left-aligned (status).
  EXPECT_EQ(to_text(table),
            "job_id  status     damping_effect_dB  note\n"
            "     1  succeeded                2.5  a, b\n"
            "     2  failed                     -  say \"x\"\n"
            "     3  007                        2  0.3\n");
  EXPECT_EQ(select_columns(table, {"note", "missing", "job_id"}).columns,
            (std::vector<std::string>{"note", "job_id"}));
}

// The time left at the rate so far, in predicted CPU seconds (closed form): 25 s of work
// in 100 s leaves 75 s of work for 300 s; under 2 % done it is not known yet; nothing
// left is 0 whatever was done.
TEST(TimeLeft, IsTheRateSoFarAppliedToTheWorkLeft) {
  EXPECT_DOUBLE_EQ(time_left_s(100, 25, 75), 300);
  EXPECT_DOUBLE_EQ(time_left_s(100, 2, 98), 4900);
  EXPECT_EQ(time_left_s(100, 1.9, 98.1), -1) << "1.9 % done";
  EXPECT_EQ(time_left_s(0, 50, 50), -1) << "no time has passed";
  EXPECT_EQ(time_left_s(100, 0, 0), 0);
  EXPECT_EQ(time_left_s(100, -5, 0), 0);
}

// A wrong cluster setting is refused as data: the option and its value in the message,
// what it accepts in the field's `accepted` (the CLI renders both).
TEST(SlurmSettings, AWrongSettingNamesItsOptionAndWhatItAccepts) {
  SlurmSettings settings;
  settings.worker_command = "/bin/sh";
  settings.cpus_per_task = -1;
  try {
    check_slurm_settings(settings);
    ADD_FAILURE() << "cpus_per_task -1 was accepted";
  } catch (const Error& e) {
    ASSERT_EQ(e.fields().size(), 1u);
    EXPECT_EQ(e.fields()[0].message, "--cpus-per-task is -1");
    EXPECT_EQ(e.fields()[0].accepted, "1 or more");
    EXPECT_EQ(std::string(e.what()), "--cpus-per-task is -1 (accepted: 1 or more)");
  }
}

}  // namespace
}  // namespace granudamp::sweeper
