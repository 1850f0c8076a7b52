// The fast path (sweeper/design_curves/fast_path.hpp, docs/design-curves.md "The fast
// path"): sweeps and optimisations with `design_map` answered from a stored map by the
// link's closed form, through real `granudamp` processes on a real SQLite file and a real
// `granudamp serve` on loopback. The map is the tiny bed of design_map_fixture.hpp (map 1,
// grid 220-240 Hz x 2-20 m/s^2). Every number a fast-path job stores is checked against
// `granudamp predict` of the same scene from the same map: the same closed form on the same
// map, so equal to the last bit (tolerance 0), and never a DEM run (no job is claimed).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

// The engine's headers (Eigen) before the server's: cpp-httplib's <resolv.h> defines _res,
// a name Eigen's products use.
#include "results/store.hpp"
#include "sweeper/sweeps/sweep.hpp"

#include "design_map_fixture.hpp"
#include "granudamp_command.hpp"
#include "serve_process.hpp"

namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using granudamp::results::JobStatus;
using granudamp::results::Store;
using granudamp::testing::DesignMaps;
using granudamp::testing::Finished;
using granudamp::testing::kQuick;

// kTinyBed as a sweep's or an optimisation's "set".
json tiny_set() {
  return {{"granules.count", 4},
          {"numerics.duration_s", 0.03},
          {"numerics.settle_max_s", 0.005},
          {"numerics.steady_state_cycles", 2}};
}

class FastPath : public DesignMaps {
 protected:
  json sweep_doc(const std::string& name, json axes) {
    return {{"name", name}, {"scene", kQuick.string()}, {"set", tiny_set()},
            {"design_map", 1},  {"axes", std::move(axes)}};
  }
  Finished sweep(const json& doc) {
    return granudamp({"sweep", file("sweep.json", doc.dump()).string(), "--db", db_});
  }
  // `predict` of the tiny bed from map 1 with `sets` (PATH=VALUE).
  json predicted(const std::vector<std::string>& sets) {
    std::vector<std::string> args = {"predict", "--db", db_, "--map", "1", "--scene", kQuick.string()};
    args.insert(args.end(), granudamp::testing::kTinyBed.begin(), granudamp::testing::kTinyBed.end());
    for (const std::string& s : sets) args.insert(args.end(), {"--set", s});
    const Finished f = granudamp(args);
    EXPECT_EQ(f.exit_code, 0) << f.err;
    return json::parse(f.out);
  }
  int sweeps() { return static_cast<int>(Store(db_).queue().sweeps_after(0, 1000).size()); }
  // The first error of a refused command's stderr that names `pointer`.
  static bool names(const Finished& f, const std::string& pointer, const std::string& words) {
    return f.err.find(pointer) != std::string::npos && f.err.find(words) != std::string::npos;
  }
};

TEST_F(FastPath, ASweepWithADesignMapIsAnsweredFromTheMapMarkedAndNeverRunAsDem) {
  const Finished f = sweep(sweep_doc("fast", {{{"path", "link.mass_kg"}, {"values", {14, 16}}},
                                              {{"path", "excitation.frequency_Hz"}, {"values", {225, 235}}}}));
  ASSERT_EQ(f.exit_code, 0) << f.err;
  Store store(db_);
  const std::vector<granudamp::results::JobRecord> jobs = store.queue().jobs(1);
  ASSERT_EQ(jobs.size(), 4u);
  std::size_t i = 0;
  for (const double mass : {14.0, 16.0}) {
    for (const double f_Hz : {225.0, 235.0}) {
      const granudamp::results::JobRecord& job = jobs[i++];
      EXPECT_EQ(job.status, JobStatus::succeeded);
      EXPECT_EQ(job.attempts, 0) << "no worker claimed it: it never ran as a DEM job";
      EXPECT_TRUE(job.settle_key.empty()) << "nothing is settled";
      EXPECT_NE(job.identity, granudamp::sweeper::job_identity(job.scene_json))
          << "its identity is never a DEM job's, so neither reuses the other";
      const json result = json::parse(store.results().result_json(job.job_id).value());
      EXPECT_EQ(result["source"], "design-curve");
      EXPECT_EQ(result["map_id"], 1);
      ASSERT_TRUE(result["warnings"].is_array() && !result["warnings"].empty());
      EXPECT_EQ(result["warnings"][0].get<std::string>().rfind("design-curve:", 0), 0u)
          << "the first warning says what it is, in every table";
      const json cli = predicted({"link.mass_kg=" + std::to_string(mass),
                                  "excitation.frequency_Hz=" + std::to_string(f_Hz)});
      for (const char* q : {"damping_effect_dB", "transmissibility_dB", "link_amplitude_m",
                            "contact_force_amplitude_N", "bare_transmissibility_dB"}) {
        EXPECT_EQ(result[q], cli[q]) << q << " at " << mass << " kg, " << f_Hz << " Hz";
        EXPECT_EQ(store.results().result_scalar(job.job_id, q), cli[q].get<double>()) << q;
      }
      EXPECT_GE(result["damping_effect_uncertainty_dB"].get<double>(), 0.0);
    }
  }
}

TEST_F(FastPath, WhatAMapCannotAnswerIsRefusedAtItsFieldAndNothingIsStored) {
  struct Case {
    json doc;
    std::string pointer, words;
  };
  json bed_axis = sweep_doc("a", {{{"path", "granules.friction_wall"}, {"values", {0.2, 0.3}}}});
  json no_map = sweep_doc("b", {{{"path", "link.mass_kg"}, {"values", {16}}}});
  no_map["design_map"] = 9;
  json other_bed = sweep_doc("c", {{{"path", "link.mass_kg"}, {"values", {16}}}});
  other_bed["set"]["granules.count"] = 5;
  json outside = sweep_doc("d", {{{"path", "link.mass_kg"}, {"values", {16}}},
                                 {{"path", "excitation.frequency_Hz"}, {"values", {230, 250}}}});
  json repeats = sweep_doc("e", {{{"path", "link.mass_kg"}, {"values", {16}}}});
  repeats["repeats"] = 2;
  const std::vector<Case> cases = {
      {bed_axis, "/axes/0/path", "granules.friction_wall"},
      {no_map, "/design_map", "no design map 9"},
      {other_bed, "/design_map", "granules.count is 4 there and 5"},
      {outside, "/axes/1", "[220, 240] Hz"},
      {repeats, "/repeats", "repeats 1"},
  };
  for (const Case& c : cases) {
    const Finished f = sweep(c.doc);
    EXPECT_EQ(f.exit_code, 2) << c.doc.dump() << "\n" << f.err;
    EXPECT_TRUE(names(f, c.pointer, c.words)) << "expected " << c.pointer << " and \"" << c.words
                                               << "\" in:\n" << f.err;
  }
  EXPECT_EQ(sweeps(), 0) << "a refused sweep stores nothing";
}

// The map measured against the coupled DEM runs of its bed in the same store, and that
// measurement carried by every fast-path answer: each error is the map's prediction (the
// command line's `predict`) less the stored coupled result, the RMS of them the error bar's
// validation term, combined in quadrature with the map's own term.
TEST_F(FastPath, TheMapsErrorAgainstTheCoupledRunsOfItsBedIsMeasuredAndCarried) {
  const Finished before = sweep(sweep_doc("unchecked", {{{"path", "link.mass_kg"}, {"values", {16}}}}));
  ASSERT_EQ(before.exit_code, 0) << before.err;
  {
    Store store(db_);
    const json r = json::parse(store.results().result_json(store.queue().jobs(1)[0].job_id).value());
    EXPECT_EQ(r["validation"]["compared"], 0);
    EXPECT_NE(r["warnings"].dump().find("has not been measured against any coupled run"), std::string::npos);
    EXPECT_EQ(r["damping_effect_uncertainty_dB"], r["uncertainty"]["map_dB"]);
  }
  const json coupled = {{"name", "coupled"}, {"scene", kQuick.string()}, {"set", tiny_set()},
                        {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", {225, 235}}}}}};
  const Finished dem = granudamp({"sweep", file("coupled.json", coupled.dump()).string(), "--db", db_});
  ASSERT_EQ(dem.exit_code, 0) << dem.err;

  const Finished checked = granudamp({"validate-map", "--db", db_, "--map", "1"});
  ASSERT_EQ(checked.exit_code, 0) << checked.err;
  const json v = json::parse(checked.out);
  ASSERT_EQ(v["compared"], 2) << v.dump(2);
  Store store(db_);
  double sum_sq = 0, largest = 0;
  for (const json& p : v["points"]) {
    const std::optional<double> stored =
        store.results().result_scalar(p["job_id"].get<std::int64_t>(), "damping_effect_dB");
    ASSERT_TRUE(stored.has_value());
    EXPECT_EQ(p["coupled_damping_effect_dB"].get<double>(), *stored);
    const json cli = predicted({"excitation.frequency_Hz=" + std::to_string(p["frequency_Hz"].get<double>())});
    EXPECT_EQ(p["predicted_damping_effect_dB"], cli["damping_effect_dB"]);
    const double error = cli["damping_effect_dB"].get<double>() - *stored;
    EXPECT_EQ(p["error_dB"].get<double>(), error);
    sum_sq += error * error;
    largest = std::max(largest, std::abs(error));
  }
  EXPECT_DOUBLE_EQ(v["rms_error_dB"].get<double>(), std::sqrt(sum_sq / 2));
  EXPECT_EQ(v["max_abs_error_dB"].get<double>(), largest);

  const Finished after = sweep(sweep_doc("checked", {{{"path", "link.mass_kg"}, {"values", {16}}}}));
  ASSERT_EQ(after.exit_code, 0) << after.err;
  const std::vector<granudamp::results::JobRecord> jobs = store.queue().jobs(3);
  ASSERT_EQ(jobs.size(), 1u);
  const json r = json::parse(store.results().result_json(jobs[0].job_id).value());
  EXPECT_EQ(r["validation"]["compared"], 2);
  EXPECT_DOUBLE_EQ(r["uncertainty"]["validation_dB"].get<double>(), v["rms_error_dB"].get<double>());
  EXPECT_DOUBLE_EQ(r["damping_effect_uncertainty_dB"].get<double>(),
                   std::hypot(r["uncertainty"]["map_dB"].get<double>(), v["rms_error_dB"].get<double>()));
}

// Characterising as a sweep: the grid's points as rig jobs of an ordinary sweep (so
// resumable and schedulable like any), assembled by map-from-sweep into the map that
// `characterise` makes of the same bed on the same grid: the same identity (characterise
// into that store then runs nothing) and, at one thread, the same points to the last bit.
// A sweep that is no grid of rig runs is refused naming --sweep.
TEST_F(FastPath, ARigSweepMakesTheMapCharacteriseMakesBitForBit) {
  json rig = {{"name", "rig"}, {"scene", kQuick.string()}, {"set", tiny_set()},
              {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", {240, 220}}},
                        {{"path", "excitation.acceleration_m_s2"}, {"values", {2, 20}}}}}};
  rig["set"]["link.model"] = "prescribed";
  const std::string db = (dir_ / "rig.sqlite").string();
  ASSERT_EQ(granudamp({"sweep", file("rig.json", rig.dump()).string(), "--db", db, "--threads-per-job", "1"}).exit_code, 0);
  // Over REST, on a copy of the store: POST /v1/sweeps/1/map stores the map (201), then
  // answers it again (200, reused); an unknown sweep is a 404.
  const std::string served_db = (dir_ / "rig-served.sqlite").string();
  std::filesystem::copy_file(db, served_db);
  json served;
  {
    granudamp::testing::Server server(dir_, served_db);
    ASSERT_GT(server.port(), 0) << server.errors();
    auto http = server.client();
    using granudamp::testing::answer_of;
    const auto stored = answer_of(http->Post("/v1/sweeps/1/map", "", "application/json"));
    ASSERT_EQ(stored.status, 201) << stored.body;
    EXPECT_EQ(stored.location, "/v1/maps/1");
    EXPECT_EQ(stored.doc()["reused"], false);
    const auto again = answer_of(http->Post("/v1/sweeps/1/map", "", "application/json"));
    EXPECT_EQ(again.status, 200) << again.body;
    EXPECT_EQ(again.doc()["reused"], true);
    EXPECT_EQ(answer_of(http->Post("/v1/sweeps/9/map", "", "application/json")).status, 404);
    served = answer_of(http->Get("/v1/maps/1")).doc();
    server.process().signal(SIGTERM);
    server.process().wait(20s);
  }
  const Finished made = granudamp({"map-from-sweep", "--db", db, "--sweep", "1", "--out", (dir_ / "from-sweep.json").string()});
  ASSERT_EQ(made.exit_code, 0) << made.err;
  EXPECT_EQ(json::parse(made.out)["map_id"], 1);
  std::vector<std::string> args = {"characterise", kQuick.string()};
  args.insert(args.end(), granudamp::testing::kTinyBed.begin(), granudamp::testing::kTinyBed.end());
  args.insert(args.end(), granudamp::testing::kGrid.begin(), granudamp::testing::kGrid.end());
  args.insert(args.end(), {"--threads", "1"});
  std::vector<std::string> here = args;
  here.insert(here.end(), {"--db", db});
  const Finished again = granudamp(here);
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_TRUE(json::parse(again.out)["reused"].get<bool>()) << "one identity over both";
  std::vector<std::string> apart = args;
  apart.insert(apart.end(), {"--out", (dir_ / "characterised.json").string()});
  ASSERT_EQ(granudamp(apart).exit_code, 0);
  const json a = json::parse(granudamp::testing::read_text(dir_ / "characterised.json"));
  const json b = json::parse(granudamp::testing::read_text(dir_ / "from-sweep.json"));
  EXPECT_EQ(a["bed"], b["bed"]);
  EXPECT_EQ(a["frequencies_Hz"], b["frequencies_Hz"]) << "the sweep's 240, 220 in increasing order";
  EXPECT_EQ(served["points"], b["points"]) << "the map over REST is the command line's";
  ASSERT_EQ(a["points"].size(), b["points"].size());
  for (std::size_t i = 0; i < a["points"].size(); ++i) {
    for (const char* q : {"frequency_Hz", "acceleration_m_s2", "in_phase_kg", "dissipative_kg", "uncertainty_kg"}) {
      EXPECT_EQ(a["points"][i][q], b["points"][i][q]) << "point " << i << " " << q;
    }
  }
  // A sweep that is no grid of rig runs.
  json coupled = rig;
  coupled["name"] = "coupled";
  coupled["set"]["link.model"] = "base-excited";
  ASSERT_EQ(granudamp({"sweep", file("coupled.json", coupled.dump()).string(), "--db", db}).exit_code, 0);
  const Finished refused = granudamp({"map-from-sweep", "--db", db, "--sweep", "2"});
  EXPECT_EQ(refused.exit_code, 2) << refused.err;
  EXPECT_NE(refused.err.find("--sweep"), std::string::npos) << refused.err;
  EXPECT_NE(refused.err.find("not a rig run"), std::string::npos) << refused.err;
  EXPECT_EQ(granudamp({"map-from-sweep", "--db", db, "--sweep", "9"}).exit_code, 2);
}

// The accuracy planner's offer (plan --db): a DEM sweep of the map's bed over the link is
// offered map 1 with its measured error (the validation's largest), said to fit a
// numerics.accuracy_dB above it and not one below it; a sweep of the bed itself gets no
// offer.
TEST_F(FastPath, ThePlannerOffersAMapOfTheSweepsBedWithItsMeasuredError) {
  const json coupled = {{"name", "coupled"}, {"scene", kQuick.string()}, {"set", tiny_set()},
                        {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", {225, 235}}}}}};
  ASSERT_EQ(granudamp({"sweep", file("coupled.json", coupled.dump()).string(), "--db", db_}).exit_code, 0);
  const json v = json::parse(granudamp({"validate-map", "--db", db_, "--map", "1"}).out);
  const double largest = v["max_abs_error_dB"].get<double>();
  ASSERT_GT(largest, 0);
  const auto offers = [&](double accuracy_dB, const std::string& axis) {
    json dem = {{"name", "dem"}, {"scene", kQuick.string()}, {"set", tiny_set()},
                {"axes", {{{"path", axis}, {"values", {14, 16}}}}}};
    if (axis == "granules.count") dem["axes"][0]["values"] = {4, 5};
    dem["set"]["numerics.accuracy_dB"] = accuracy_dB;
    const Finished f = granudamp({"plan", file("dem.json", dem.dump()).string(), "--db", db_, "--format", "json"});
    EXPECT_EQ(f.exit_code, 0) << f.err;
    return json::parse(f.out).value("design_map_offers", json::array());
  };
  const json fits = offers(largest * 2, "link.mass_kg");
  ASSERT_EQ(fits.size(), 1u) << fits.dump();
  EXPECT_EQ(fits[0]["map_id"], 1);
  EXPECT_EQ(fits[0]["compared"], 2);
  EXPECT_EQ(fits[0]["max_abs_error_dB"].get<double>(), largest);
  EXPECT_TRUE(fits[0]["fits"].get<bool>());
  const json above = offers(largest / 2, "link.mass_kg");
  ASSERT_EQ(above.size(), 1u);
  EXPECT_FALSE(above[0]["fits"].get<bool>());
  EXPECT_TRUE(offers(largest * 2, "granules.count").empty()) << "an axis of the bed: no offer";
}

// "design_map": "auto": the map answers where its measured error fits numerics.accuracy_dB
// (the same test as the planner's offer), and the jobs run as DEM where it does not (an
// unmeasured map, a target below its error): issue 37 §2's "the fast path where its
// validated error fits, else coupled jobs", for sweeps and optimisations alike.
TEST_F(FastPath, AutoTakesTheMapWhereItsMeasuredErrorFitsAndRunsDemWhereNot) {
  const auto sweep_auto = [&](const std::string& name, double accuracy_dB) {
    json doc = sweep_doc(name, {{{"path", "link.mass_kg"}, {"values", {15, 17}}}});
    doc["design_map"] = "auto";
    doc["set"]["numerics.accuracy_dB"] = accuracy_dB;
    return sweep(doc);
  };
  const auto answered = [&](std::int64_t sweep_id) {
    Store store(db_);
    int from_map = 0;
    for (const auto& job : store.queue().jobs(sweep_id)) {
      const json r = json::parse(store.results().result_json(job.job_id).value());
      from_map += r.value("source", "") == "design-curve" && job.attempts == 0;
    }
    return from_map;
  };
  const Finished unmeasured = sweep_auto("auto-unmeasured", 5);
  ASSERT_EQ(unmeasured.exit_code, 0) << unmeasured.err;
  EXPECT_NE(unmeasured.err.find("its jobs run as DEM"), std::string::npos) << unmeasured.err;
  EXPECT_EQ(answered(1), 0) << "an unmeasured map is not taken";

  const json coupled = {{"name", "coupled"}, {"scene", kQuick.string()}, {"set", tiny_set()},
                        {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", {225, 235}}}}}};
  ASSERT_EQ(granudamp({"sweep", file("coupled.json", coupled.dump()).string(), "--db", db_}).exit_code, 0);
  const double largest =
      json::parse(granudamp({"validate-map", "--db", db_, "--map", "1"}).out)["max_abs_error_dB"].get<double>();
  const Finished fits = sweep_auto("auto-fits", largest * 2);
  ASSERT_EQ(fits.exit_code, 0) << fits.err;
  EXPECT_NE(fits.err.find("answered from design map 1"), std::string::npos) << fits.err;
  EXPECT_EQ(answered(3), 2);
  const Finished above = sweep_auto("auto-above", largest / 2);
  ASSERT_EQ(above.exit_code, 0) << above.err;
  EXPECT_EQ(answered(4), 0) << "a target below the map's error runs DEM";

  json opt = {{"name", "auto-opt"},
              {"scene", kQuick.string()},
              {"set", tiny_set()},
              {"design_map", "auto"},
              {"variables", {{{"path", "link.mass_kg"}, {"lower", 14}, {"upper", 17}}}},
              {"objective", {{"quantity", "transmissibility_dB"}, {"goal", "minimise"}}},
              {"max_evaluations", 8}};
  opt["set"]["numerics.accuracy_dB"] = largest * 2;
  const Finished o = granudamp({"optimise", file("opt.json", opt.dump()).string(), "--db", db_, "--format", "json"});
  ASSERT_EQ(o.exit_code, 0) << o.err;
  const json out = json::parse(o.out);
  ASSERT_GT(out["evaluations"].get<int>(), 0);
  for (const json& e : out["history"]) {
    if (!e["sweep_id"].is_number()) continue;
    const std::int64_t id = e["sweep_id"].get<std::int64_t>();
    EXPECT_EQ(answered(id), static_cast<int>(Store(db_).queue().jobs(id).size()))
        << "every job of the evaluation's sweep from the map: " << e.dump();
  }
}

// Over HTTP: POST /v1/sweeps with design_map is created with every job succeeded at once
// (answered, not queued), the same numbers as the command line's; a map the store lacks
// is 422 at /design_map; the dry run costs nothing and says why; GET /v1/maps/{id}/validation
// answers what `validate-map` prints.
TEST_F(FastPath, TheServerAnswersADesignMapSweepAtOnceAndRefusesAnUnknownMap) {
  granudamp::testing::Server server(dir_, db_);
  ASSERT_GT(server.port(), 0) << server.errors();
  auto http = server.client();
  using granudamp::testing::answer_of;
  json doc = sweep_doc("over-http", {{{"path", "link.mass_kg"}, {"values", {15, 17}}}});
  std::ifstream quick(kQuick);
  doc["scene"] = json::parse(quick);

  const auto dry = answer_of(http->Post("/v1/sweeps?dry_run=true", doc.dump(), "application/json"));
  ASSERT_EQ(dry.status, 200) << dry.body;
  EXPECT_EQ(dry.doc()["predicted_cpu_s"], 0);
  EXPECT_EQ(dry.doc()["jobs"][0]["source"], "design-curve");

  const auto created = answer_of(http->Post("/v1/sweeps", doc.dump(), "application/json"));
  ASSERT_EQ(created.status, 201) << created.body;
  const auto jobs = answer_of(http->Get("/v1/jobs?sweep=1"));
  ASSERT_EQ(jobs.status, 200) << jobs.body;
  const json listed = jobs.doc();
  ASSERT_EQ(listed["jobs"].size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const json& job = listed["jobs"][i];
    EXPECT_EQ(job["status"], "succeeded") << "answered when it was created";
    const auto one = answer_of(http->Get("/v1/jobs/" + std::to_string(job["id"].get<int>())));
    ASSERT_EQ(one.status, 200) << one.body;
    const json result = one.doc()["result"];
    EXPECT_EQ(result["source"], "design-curve") << one.body;
    EXPECT_EQ(result["damping_effect_dB"],
              predicted({"link.mass_kg=" + std::string(i == 0 ? "15" : "17")})["damping_effect_dB"]);
  }

  // The map's validation over HTTP is the command line's, every number exactly.
  const Finished cli = granudamp({"validate-map", "--db", db_, "--map", "1"});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  const auto validation = answer_of(http->Get("/v1/maps/1/validation"));
  ASSERT_EQ(validation.status, 200) << validation.body;
  EXPECT_EQ(validation.doc(), json::parse(cli.out));
  EXPECT_EQ(answer_of(http->Get("/v1/maps/9/validation")).status, 404);

  doc["name"] = "unknown-map";
  doc["design_map"] = 7;
  const auto unknown = answer_of(http->Post("/v1/sweeps", doc.dump(), "application/json"));
  EXPECT_EQ(unknown.status, 422) << unknown.body;
  EXPECT_NE(unknown.body.find("\"/design_map\""), std::string::npos) << unknown.body;
  EXPECT_EQ(answer_of(http->Get("/v1/sweeps")).doc()["sweeps"].size(), 1u) << "nothing stored";
  server.process().signal(SIGTERM);
  server.process().wait(20s);
}

// An optimisation of the link against the map: with the tiny bed's mass near zero, the
// transmissibility at 230 Hz falls monotonically as the link's mass moves below the
// resonant k / w^2 = 18.0 kg (the closed form of docs/model.md), so over 14-17 kg its
// minimum is at the lower bound; every evaluation is answered from the map (no job runs).
TEST_F(FastPath, AnOptimisationOfTheLinkIsAnsweredFromTheMapAndFindsTheClosedFormsOptimum) {
  const json opt = {{"name", "fast-opt"},
                    {"scene", kQuick.string()},
                    {"set", tiny_set()},
                    {"design_map", 1},
                    {"variables", {{{"path", "link.mass_kg"}, {"lower", 14}, {"upper", 17}}}},
                    {"objective", {{"quantity", "transmissibility_dB"}, {"goal", "minimise"}}},
                    {"max_evaluations", 20}};
  const Finished f =
      granudamp({"optimise", file("opt.json", opt.dump()).string(), "--db", db_, "--format", "json"});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const json out = json::parse(f.out);
  const double best_mass = out["best"]["design"]["link.mass_kg"].get<double>();
  EXPECT_NEAR(best_mass, 14.0, 0.05) << out.dump(2);
  Store store(db_);
  for (const auto& sweep : store.queue().sweeps_after(0, 1000)) {
    for (const auto& job : store.queue().jobs(sweep.sweep_id)) {
      EXPECT_EQ(job.attempts, 0) << "job " << job.job_id << " ran as DEM";
    }
  }
  const json cli = predicted({"link.mass_kg=" + granudamp::sweeper::value_text(best_mass)});
  EXPECT_EQ(out["best"]["objective"], cli["transmissibility_dB"]);

  struct Case {
    json change;
    std::string pointer;
  };
  for (const Case& c : std::vector<Case>{
           {{{"variables", {{{"path", "granules.friction_wall"}, {"lower", 0.1}, {"upper", 0.5}}}}},
            "/variables/0/path"},
           {{{"objective", {{"quantity", "energy.dissipated_normal_J"}, {"goal", "maximise"}}}},
            "/objective/quantity"},
           {{{"fidelities", {{{"name", "short"}, {"set", {{"numerics.duration_s", 0.02}}}},
                             {{"name", "long"}, {"set", {{"numerics.duration_s", 0.03}}}}}}},
            "/fidelities"},
           {{{"design_map", 5}}, "/design_map"}}) {
    json refused = opt;
    refused.update(c.change);
    refused["name"] = "refused";
    const Finished r = granudamp({"optimise", file("bad.json", refused.dump()).string(), "--db", db_});
    EXPECT_EQ(r.exit_code, 2) << refused.dump() << "\n" << r.err;
    EXPECT_NE(r.err.find(c.pointer), std::string::npos) << c.pointer << " in:\n" << r.err;
  }
}

// A band objective on the fast path (issue 37 §2): the largest T over 222-238 Hz minimised
// over the link's mass, every evaluation answered from the map. Checked against a scan of
// `predict` over the band at every whole kilogram from 14 to 22: the optimum is no worse
// than the scan's best (the scan holds the bounds, where the search also looks) and is the
// band's largest T that `predict` gives at the design it names.
TEST_F(FastPath, ABandObjectiveIsAnsweredFromTheMapAndIsNoWorseThanAScanOfPredict) {
  const std::vector<double> band = {222, 226, 230, 234, 238};
  const json opt = {{"name", "fast-band"},
                    {"scene", kQuick.string()},
                    {"set", tiny_set()},
                    {"design_map", 1},
                    {"variables", {{{"path", "link.mass_kg"}, {"lower", 14}, {"upper", 22}}}},
                    {"objective", {{"quantity", "transmissibility_dB"}, {"goal", "minimise"},
                                   {"band", {{"start", 222}, {"stop", 238}, {"num", 5}}}, {"reduce", "max"}}},
                    {"max_evaluations", 30}};
  const Finished f =
      granudamp({"optimise", file("band.json", opt.dump()).string(), "--db", db_, "--format", "json"});
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const json out = json::parse(f.out);
  const auto band_max = [&](double mass) {
    double worst = -1e300;
    for (const double hz : band) {
      worst = std::max(worst, predicted({"link.mass_kg=" + granudamp::sweeper::value_text(mass),
                                         "excitation.frequency_Hz=" + granudamp::sweeper::value_text(hz)})
                                  ["transmissibility_dB"].get<double>());
    }
    return worst;
  };
  double scanned = 1e300;
  for (int mass = 14; mass <= 22; ++mass) scanned = std::min(scanned, band_max(mass));
  const double best = out["best"]["objective"].get<double>();
  EXPECT_LE(best, scanned + 1e-12) << out.dump(2);
  EXPECT_EQ(best, band_max(out["best"]["design"]["link.mass_kg"].get<double>()));
  Store store(db_);
  for (const auto& sweep : store.queue().sweeps_after(0, 1000)) {
    for (const auto& job : store.queue().jobs(sweep.sweep_id)) EXPECT_EQ(job.attempts, 0);
  }
}

}  // namespace
