// Design maps in the store (results/design_maps.hpp, sweeper/design_curves/maps.hpp,
// docs/design-curves.md "Stored maps"): the store's rows byte for byte, and, through real
// `granudamp` processes on a real SQLite file and a real `granudamp serve` on loopback,
// identity and reuse, predict from a stored map against the same map as a file, export and
// import, and the /v1/maps routes with their refusals. The bed is tiny (four 6 mm granules,
// 0.03 s a point, a 2 x 2 grid: a few seconds of DEM for the whole suite).
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <chrono>
#include <thread>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "engine/scene.hpp"
#include "design_map_fixture.hpp"
#include "granudamp_command.hpp"
#include "results/error.hpp"
#include "results/store.hpp"
#include "serve_process.hpp"
#include "temp_dir_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;
using granudamp::results::Store;
using granudamp::results::StoreError;
using granudamp::testing::Finished;
using granudamp::testing::kQuick;
using granudamp::testing::read_text;

using granudamp::testing::count_of;
using granudamp::testing::DesignMaps;
using granudamp::testing::characterise_args;
using granudamp::testing::kGrid;
using granudamp::testing::kTinyBed;

TEST_F(DesignMaps, ACharacterisedMapIsStoredWithItsIdentityAndAnsweredWithItsId) {
  const json answer = json::parse(first_.out);
  EXPECT_EQ(answer["map_id"], 1);
  EXPECT_EQ(answer["reused"], false);
  EXPECT_EQ(answer["points"], 4);
  EXPECT_EQ(count_of(first_.err, "granudamp: characterise: point "), 4u) << first_.err;
  Store store(db_, Store::Access::read_only);
  const auto stored = store.design_maps().map(1);
  ASSERT_TRUE(stored);
  // The file and the store hold one document: the same JSON value (the file indented).
  EXPECT_EQ(json::parse(stored->map_json), json::parse(read_text(dir_ / "map.json")));
  EXPECT_EQ(stored->engine_version, granudamp::kEngineVersion);
  EXPECT_EQ(stored->identity.size(), 64u);
  EXPECT_EQ(json::parse(stored->map_json)["bed"]["link"]["model"], "prescribed");
  // The shell's view of the points reads them out of the document, in its order, each
  // number through SQLite's own text-to-double conversion (held to 4 ulps, gtest's
  // DOUBLE_EQ: the view is for reading; the code reads the document itself).
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open_v2(db_.c_str(), &raw, SQLITE_OPEN_READONLY, nullptr), SQLITE_OK);
  sqlite3_stmt* points = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(raw,
                               "SELECT point, frequency_Hz, acceleration_m_s2, in_phase_kg, "
                               "dissipative_kg FROM design_map_points WHERE map_id = 1 ORDER BY point",
                               -1, &points, nullptr),
            SQLITE_OK)
      << sqlite3_errmsg(raw);
  const json doc = json::parse(stored->map_json);
  std::size_t n = 0;
  for (; sqlite3_step(points) == SQLITE_ROW; ++n) {
    ASSERT_LT(n, doc["points"].size());
    const json& p = doc["points"][n];
    EXPECT_EQ(sqlite3_column_int(points, 0), static_cast<int>(n));
    EXPECT_DOUBLE_EQ(sqlite3_column_double(points, 1), p["frequency_Hz"].get<double>());
    EXPECT_DOUBLE_EQ(sqlite3_column_double(points, 2), p["acceleration_m_s2"].get<double>());
    EXPECT_DOUBLE_EQ(sqlite3_column_double(points, 3), p["in_phase_kg"].get<double>());
    EXPECT_DOUBLE_EQ(sqlite3_column_double(points, 4), p["dissipative_kg"].get<double>());
  }
  sqlite3_finalize(points);
  sqlite3_close(raw);
  EXPECT_EQ(n, 4u);
}

// A characterisation with nowhere to keep its map is refused before anything runs.
TEST_F(DesignMaps, CharacterisingWithNeitherDbNorOutIsRefused) {
  const Finished f = granudamp(characterise_args("", ""));
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("neither --db nor --out"), std::string::npos) << f.err;
  EXPECT_EQ(count_of(f.err, "granudamp: characterise: point "), 0u);
}

// The same bed on the same grid again, here from a scene whose excitation differs (every
// point sets its own, so it is no part of the bed): no DEM runs, map 1 is answered at once
// and written to --out as stored. Another grid is another map, and runs.
TEST_F(DesignMaps, CharacterisingTheSameBedAgainRunsNothingAndAnswersTheStoredMap) {
  const Finished again = granudamp(characterise_args(
      db_, dir_ / "again.json", {"--set", "excitation.frequency_Hz=250", "--format", "json"}));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  const json answer = json::parse(again.out);
  EXPECT_EQ(answer["map_id"], 1);
  EXPECT_EQ(answer["reused"], true);
  EXPECT_EQ(count_of(again.err, "granudamp: characterise: point "), 0u) << "no DEM: " << again.err;
  EXPECT_NE(again.err.find("reused map 1"), std::string::npos) << again.err;
  EXPECT_EQ(read_text(dir_ / "again.json"), read_text(dir_ / "map.json")) << "byte for byte";

  const Finished other = granudamp({"characterise", kQuick.string(), kTinyBed[0], kTinyBed[1],
                                    kTinyBed[2], kTinyBed[3], kTinyBed[4], kTinyBed[5], kTinyBed[6],
                                    kTinyBed[7], "--frequencies", "230", "--accelerations", "2,20",
                                    "--db", db_, "--format", "text"});
  ASSERT_EQ(other.exit_code, 0) << other.err;
  EXPECT_NE(other.out.find("map 2: 2 points"), std::string::npos) << other.out;
  EXPECT_EQ(count_of(other.err, "granudamp: characterise: point "), 2u) << other.err;
}

// The same bed on the same grid by continuation (docs/design-curves.md "Continuation") is
// another map: another identity (map 2 beside the suite's map 1 of independent runs),
// `continuation: true`, each point's hysteresis (a number where the point is visited on
// the way up and down, null at the top acceleration), and reused when asked for again.
TEST_F(DesignMaps, AContinuationIsAnotherMapWithItsHysteresisAndIsReusedByItsIdentity) {
  const Finished made = granudamp(characterise_args(db_, dir_ / "continued.json", {"--continuation"}));
  ASSERT_EQ(made.exit_code, 0) << made.err;
  EXPECT_EQ(json::parse(made.out)["map_id"], 2);
  EXPECT_EQ(json::parse(made.out)["reused"], false);
  EXPECT_EQ(count_of(made.err, "granudamp: characterise: point "), 4u) << made.err;
  const json map = json::parse(read_text(dir_ / "continued.json"));
  EXPECT_EQ(map["continuation"], true);
  ASSERT_EQ(map["points"].size(), 4u);
  for (const json& p : map["points"]) {
    if (p["acceleration_m_s2"] == 2) {
      EXPECT_TRUE(p["hysteresis_kg"].is_number()) << p.dump();
      EXPECT_GE(p["hysteresis_kg"].get<double>(), 0.0);
    } else {
      EXPECT_TRUE(p["hysteresis_kg"].is_null()) << p.dump();
    }
  }
  EXPECT_FALSE(json::parse(read_text(dir_ / "map.json")).contains("continuation"))
      << "a map of independent runs says nothing of it";
  // What each cost in rig excitation: four points, or four up and two down, of 0.03 s.
  EXPECT_NEAR(json::parse(read_text(dir_ / "map.json"))["excitation_s"].get<double>(), 4 * 0.03, 1e-9);
  EXPECT_NEAR(map["excitation_s"].get<double>(), 6 * 0.03, 1e-9);
  const Finished again = granudamp(characterise_args(db_, "", {"--continuation"}));
  ASSERT_EQ(again.exit_code, 0) << again.err;
  EXPECT_EQ(json::parse(again.out)["map_id"], 2);
  EXPECT_EQ(json::parse(again.out)["reused"], true);
  EXPECT_EQ(count_of(again.err, "granudamp: characterise: point "), 0u) << again.err;
  // Steps after the first held 0.02 s: a third map; --step-s alone is refused by name.
  const Finished shorter = granudamp(
      characterise_args(db_, dir_ / "shorter.json", {"--continuation", "--step-s", "0.02"}));
  ASSERT_EQ(shorter.exit_code, 0) << shorter.err;
  EXPECT_EQ(json::parse(shorter.out)["map_id"], 3);
  const json held = json::parse(read_text(dir_ / "shorter.json"));
  EXPECT_EQ(held["step_s"], 0.02);
  EXPECT_NEAR(held["excitation_s"].get<double>(), 0.03 + 5 * 0.02, 1e-9);
  const Finished alone = granudamp(characterise_args(db_, "", {"--step-s", "0.02"}));
  EXPECT_EQ(alone.exit_code, 2) << alone.err;
  EXPECT_NE(alone.err.find("--step-s"), std::string::npos) << alone.err;
}

// The stored map and the same map as a file give the same answer, every number exactly,
// for the scene as it is and with another link mass and frequency.
TEST_F(DesignMaps, PredictFromAStoredMapEqualsPredictFromTheSameMapAsAFile) {
  for (const std::vector<std::string>& sets :
       {std::vector<std::string>{},
        std::vector<std::string>{"--set", "link.mass_kg=16", "--set", "excitation.frequency_Hz=225"}}) {
    const Finished stored = predict_stored("1", sets);
    const Finished file = predict_file(sets);
    ASSERT_EQ(stored.exit_code, 0) << stored.err;
    ASSERT_EQ(file.exit_code, 0) << file.err;
    json a = json::parse(stored.out), b = json::parse(file.out);
    EXPECT_EQ(a["map_id"], 1);
    EXPECT_EQ(b["map"], (dir_ / "map.json").string());
    a.erase("map_id");
    b.erase("map");
    EXPECT_EQ(a, b);
    EXPECT_EQ(a["source"], "design-curve");
    EXPECT_GE(a["branches"].size(), 1u);
  }
}

TEST_F(DesignMaps, AnUnknownOrMalformedMapIdIsRefusedNamingMap) {
  const Finished unknown = predict_stored("7");
  EXPECT_EQ(unknown.exit_code, 2) << unknown.err;
  EXPECT_NE(unknown.err.find("--map 7: no map 7 in"), std::string::npos) << unknown.err;
  EXPECT_EQ(unknown.out, "");
  const Finished word = predict_stored("first");
  EXPECT_EQ(word.exit_code, 2) << word.err;
  EXPECT_NE(word.err.find("--map first"), std::string::npos) << word.err;
  EXPECT_NE(word.err.find("a map id (a positive integer)"), std::string::npos) << word.err;
}

TEST_F(DesignMaps, AnExcitationOutsideTheStoredMapIsRefusedWithItsRange) {
  const Finished f = predict_stored("1", {"--set", "excitation.frequency_Hz=250"});
  EXPECT_EQ(f.exit_code, 2) << f.err;
  EXPECT_NE(f.err.find("/excitation/frequency_Hz"), std::string::npos) << f.err;
  EXPECT_NE(f.err.find("[220, 240] Hz"), std::string::npos) << f.err;
  EXPECT_EQ(f.out, "");
}

// Export the store, import it into another: the map arrives under its identity, byte for
// byte, and characterising its bed there runs nothing. Importing again adds nothing; an
// export whose map identity was edited is refused whole.
TEST_F(DesignMaps, AnExportedMapImportedElsewhereIsReusedByIdentity) {
  const fs::path file = dir_ / "maps.jsonl.gz";
  const Finished exported = granudamp({"export", "--db", db_, "--out", file.string()});
  ASSERT_EQ(exported.exit_code, 0) << exported.err;
  EXPECT_NE(exported.err.find("1 design map(s)"), std::string::npos) << exported.err;
  const std::string other = (dir_ / "other.sqlite").string();
  const Finished imported = granudamp({"import", "--db", other, file.string()});
  ASSERT_EQ(imported.exit_code, 0) << imported.err;
  EXPECT_NE(imported.out.find("1 design map(s) stored, 0 already in the store"), std::string::npos)
      << imported.out;
  {
    Store a(db_, Store::Access::read_only), b(other, Store::Access::read_only);
    const auto original = a.design_maps().map(1);
    const auto copy = b.design_maps().map(1);
    ASSERT_TRUE(original && copy);
    EXPECT_EQ(copy->map_json, original->map_json) << "byte for byte";
    EXPECT_EQ(copy->identity, original->identity);
  }
  const Finished reused = granudamp(characterise_args(other, ""));
  ASSERT_EQ(reused.exit_code, 0) << reused.err;
  EXPECT_EQ(json::parse(reused.out)["reused"], true);
  EXPECT_EQ(count_of(reused.err, "granudamp: characterise: point "), 0u) << reused.err;
  const Finished twice = granudamp({"import", "--db", other, file.string()});
  ASSERT_EQ(twice.exit_code, 0) << twice.err;
  EXPECT_NE(twice.out.find("0 design map(s) stored, 1 already in the store"), std::string::npos)
      << twice.out;

  const fs::path plain = dir_ / "maps.jsonl";
  ASSERT_EQ(granudamp({"export", "--db", db_, "--out", plain.string()}).exit_code, 0);
  std::string text = read_text(plain);
  const std::size_t at = text.find("\"identity\":\"") + 12;
  text[at] = text[at] == 'a' ? 'b' : 'a';
  std::ofstream(dir_ / "edited.jsonl") << text;
  const std::string third = (dir_ / "third.sqlite").string();
  const Finished refused = granudamp({"import", "--db", third, (dir_ / "edited.jsonl").string()});
  EXPECT_EQ(refused.exit_code, 2) << refused.err;
  EXPECT_NE(refused.err.find("edited or damaged"), std::string::npos) << refused.err;
  EXPECT_FALSE(fs::exists(third)) << "a refused file leaves no new database";
}

// The store's rows: the document back byte for byte, one row per identity (the first kept),
// pages in id order, and a changed byte refused as damage, never served.
TEST_F(DesignMaps, TheStoreKeepsEachMapByteForByteOncePerIdentity) {
  const std::string db = (dir_ / "rows.sqlite").string();
  const std::string doc = R"({"points":[{"in_phase_kg":0.1000000000000000055511151231257827}],"x":1.5e-300})";
  {
    Store store(db);
    const auto first = store.design_maps().put("id-a", "granudamp-engine 0.1.0", doc);
    EXPECT_TRUE(first.stored);
    const auto again = store.design_maps().put("id-a", "granudamp-engine 0.1.0", "{\"other\":1}");
    EXPECT_FALSE(again.stored);
    EXPECT_EQ(again.map_id, first.map_id);
    const auto second = store.design_maps().put("id-b", "granudamp-engine 0.1.0", "{}");
    EXPECT_TRUE(second.stored);
    EXPECT_EQ(store.design_maps().map(first.map_id)->map_json, doc);
    EXPECT_EQ(store.design_maps().map_with_identity("id-a")->map_id, first.map_id);
    EXPECT_FALSE(store.design_maps().map(99));
    const auto page = store.design_maps().maps_after(first.map_id, 10);
    ASSERT_EQ(page.size(), 1u);
    EXPECT_EQ(page[0].identity, "id-b");
  }
  sqlite3* raw = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &raw), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(raw, "UPDATE design_maps SET map_json = '{\"other\":2}' WHERE identity = 'id-b'",
                         nullptr, nullptr, nullptr),
            SQLITE_OK);
  sqlite3_close(raw);
  Store store(db);
  try {
    store.design_maps().map(2);
    FAIL() << "a changed document must not be served";
  } catch (const StoreError& e) {
    EXPECT_EQ(e.fault(), granudamp::results::StoreFault::damaged);
    EXPECT_NE(std::string(e.what()).find("map 2"), std::string::npos) << e.what();
  }
}

// The routes over a real server on loopback: the listing, the document, a prediction that
// is exactly the CLI's, and the refusals as problems naming the field.
TEST_F(DesignMaps, TheMapRoutesListServeAndPredictAsTheCommandLineDoes) {
  const Finished cli = predict_stored("1", {"--set", "link.mass_kg=16"});
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  granudamp::testing::Server server(dir_, db_);
  ASSERT_GT(server.port(), 0) << server.errors();
  auto http = server.client();
  using granudamp::testing::answer_of;

  const auto list = answer_of(http->Get("/v1/maps"));
  ASSERT_EQ(list.status, 200) << list.body;
  ASSERT_EQ(list.doc()["maps"].size(), 1u);
  EXPECT_EQ(list.doc()["maps"][0]["id"], 1);
  EXPECT_EQ(list.doc()["maps"][0]["points"], 4);
  EXPECT_EQ(list.doc()["maps"][0]["frequencies_Hz"], json({220.0, 240.0}));
  EXPECT_TRUE(list.doc()["next_page_token"].is_null());
  EXPECT_EQ(answer_of(http->Get("/v1/maps?page_size=0")).status, 400);

  const auto one = answer_of(http->Get("/v1/maps/1"));
  ASSERT_EQ(one.status, 200) << one.body;
  json doc = one.doc();
  EXPECT_EQ(doc["map_id"], 1);
  for (const char* added : {"map_id", "identity", "created_unix_s", "links"}) doc.erase(added);
  EXPECT_EQ(doc, json::parse(read_text(dir_ / "map.json"))) << "the document as stored";
  const auto missing = answer_of(http->Get("/v1/maps/9"));
  EXPECT_EQ(missing.status, 404);
  EXPECT_EQ(missing.content_type, "application/problem+json");

  std::ifstream quick(kQuick);
  const json scene = json::parse(quick);
  const auto predicted = answer_of(http->Post(
      "/v1/maps/1/predict", json{{"scene", scene}, {"set", {{"link.mass_kg", 16}}}}.dump(),
      "application/json"));
  ASSERT_EQ(predicted.status, 200) << predicted.body;
  EXPECT_EQ(predicted.doc(), json::parse(cli.out)) << "the same answer, every number exactly";

  const auto outside = answer_of(http->Post(
      "/v1/maps/1/predict", json{{"scene", scene}, {"set", {{"excitation.frequency_Hz", 250}}}}.dump(),
      "application/json"));
  EXPECT_EQ(outside.status, 422) << outside.body;
  ASSERT_EQ(outside.content_type, "application/problem+json");
  bool named = false;
  const json problem = outside.doc();
  for (const json& e : problem["errors"]) {
    named = named || (e["pointer"] == "/scene/excitation/frequency_Hz" &&
                      e["detail"].get<std::string>().find("[220, 240] Hz") != std::string::npos);
  }
  EXPECT_TRUE(named) << outside.body;

  const auto no_map = answer_of(http->Post("/v1/maps/9/predict", json{{"scene", scene}}.dump(),
                                           "application/json"));
  EXPECT_EQ(no_map.status, 404) << no_map.body;
  const auto no_scene = answer_of(http->Post("/v1/maps/1/predict", "{}", "application/json"));
  EXPECT_EQ(no_scene.status, 400) << no_scene.body;
  EXPECT_NE(no_scene.body.find("\"/scene\""), std::string::npos) << no_scene.body;
  const auto stray = answer_of(http->Post("/v1/maps/1/predict",
                                          json{{"scene", scene}, {"sett", json::object()}}.dump(),
                                          "application/json"));
  EXPECT_EQ(stray.status, 400) << stray.body;
  EXPECT_NE(stray.body.find("\"/sett\""), std::string::npos) << stray.body;
  server.process().signal(SIGTERM);
  server.process().wait(20s);
}

// POST /v1/maps on a store without the map: queued (202) for the server's characteriser,
// followed at its request until it succeeds, then the same request is answered from the
// store (200, reused); the command line's characterisation of the same bed on the same
// grid is the same identity, so it runs nothing. A grid the map would refuse is refused.
TEST_F(DesignMaps, AMapAskedForOverHttpIsCharacterisedByTheServerAndThenReused) {
  const std::string db = (dir_ / "served.sqlite").string();
  granudamp::testing::Server server(dir_, db);
  ASSERT_GT(server.port(), 0) << server.errors();
  auto http = server.client();
  using granudamp::testing::answer_of;
  std::ifstream quick(kQuick);
  const json ask = {{"scene", json::parse(quick)},
                    {"set",
                     {{"granules.count", 4},
                      {"numerics.duration_s", 0.03},
                      {"numerics.settle_max_s", 0.005},
                      {"numerics.steady_state_cycles", 2}}},
                    {"frequencies_Hz", {220, 240}},
                    {"accelerations_m_s2", {2, 20}}};
  const auto queued = answer_of(http->Post("/v1/maps", ask.dump(), "application/json"));
  ASSERT_EQ(queued.status, 202) << queued.body;
  EXPECT_EQ(queued.location, "/v1/map-requests/1");
  EXPECT_EQ(queued.doc()["id"], 1);
  json request;
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  while (std::chrono::steady_clock::now() < deadline) {
    request = answer_of(http->Get("/v1/map-requests/1")).doc();
    if (request["status"] == "succeeded" || request["status"] == "failed") break;
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_EQ(request["status"], "succeeded") << request.dump();
  EXPECT_EQ(request["map_id"], 1);
  const auto reused = answer_of(http->Post("/v1/maps", ask.dump(), "application/json"));
  ASSERT_EQ(reused.status, 200) << reused.body;
  EXPECT_EQ(reused.doc()["id"], 1);
  EXPECT_EQ(reused.doc()["reused"], true);
  EXPECT_EQ(reused.location, "/v1/maps/1");
  EXPECT_EQ(answer_of(http->Get("/v1/maps/1")).doc()["points"].size(), 4u);

  const Finished cli = granudamp(characterise_args(db, ""));
  ASSERT_EQ(cli.exit_code, 0) << cli.err;
  EXPECT_EQ(json::parse(cli.out)["map_id"], 1);
  EXPECT_EQ(json::parse(cli.out)["reused"], true) << "one identity over HTTP and the command line";
  EXPECT_EQ(count_of(cli.err, "granudamp: characterise: point "), 0u) << cli.err;

  json inverted = ask;
  inverted["frequencies_Hz"] = {240, 220};
  const auto refused = answer_of(http->Post("/v1/maps", inverted.dump(), "application/json"));
  EXPECT_EQ(refused.status, 422) << refused.body;
  EXPECT_NE(refused.body.find("\"/frequencies_Hz\""), std::string::npos) << refused.body;
  json word = ask;
  word["accelerations_m_s2"] = "high";
  const auto malformed = answer_of(http->Post("/v1/maps", word.dump(), "application/json"));
  EXPECT_EQ(malformed.status, 400) << malformed.body;
  EXPECT_NE(malformed.body.find("\"/accelerations_m_s2\""), std::string::npos) << malformed.body;
  json yes = ask;
  yes["continuation"] = "yes";
  const auto not_boolean = answer_of(http->Post("/v1/maps", yes.dump(), "application/json"));
  EXPECT_EQ(not_boolean.status, 400) << not_boolean.body;
  EXPECT_NE(not_boolean.body.find("\"/continuation\""), std::string::npos) << not_boolean.body;
  json step = ask;
  step["step_s"] = 0.02;
  const auto without = answer_of(http->Post("/v1/maps", step.dump(), "application/json"));
  EXPECT_EQ(without.status, 422) << without.body;
  EXPECT_NE(without.body.find("\"/step_s\""), std::string::npos) << without.body;
  EXPECT_EQ(answer_of(http->Get("/v1/map-requests/9")).status, 404);
  server.process().signal(SIGTERM);
  EXPECT_EQ(server.process().wait(20s), 0) << server.errors();
}

// A characterisation running on a server that `signal` stops: SIGTERM ends the server
// cleanly (exit 0) with the request queued again; SIGKILL leaves it "running" in the store,
// as a dead server would. Either way nothing is stored, and the next server on the store
// (requeueing what a dead one left running) finishes it: one map of four points. Points of
// 1 s of excitation (about 1.2 s of one core each, tests/api_test.cpp's measure) keep it
// running long enough to be stopped.
void stopped_characterisation_is_finished_by_the_next_server(const fs::path& dir, int signal) {
  const std::string db = (dir / "stopped.sqlite").string();
  std::ifstream quick(kQuick);
  const json ask = {{"scene", json::parse(quick)},
                    {"set",
                     {{"granules.count", 4},
                      {"numerics.duration_s", 1.0},
                      {"numerics.settle_max_s", 0.005},
                      {"numerics.steady_state_cycles", 2}}},
                    {"frequencies_Hz", {220, 240}},
                    {"accelerations_m_s2", {2, 20}}};
  using granudamp::testing::answer_of;
  auto status_of_request = [&](granudamp::testing::Server& server) {
    return answer_of(server.client()->Get("/v1/map-requests/1")).doc()["status"].get<std::string>();
  };
  {
    granudamp::testing::Server server(dir, db);
    ASSERT_GT(server.port(), 0) << server.errors();
    ASSERT_EQ(answer_of(server.client()->Post("/v1/maps", ask.dump(), "application/json")).status, 202);
    const auto deadline = std::chrono::steady_clock::now() + 60s;
    while (std::chrono::steady_clock::now() < deadline && status_of_request(server) != "running") {
      std::this_thread::sleep_for(20ms);
    }
    ASSERT_EQ(status_of_request(server), "running");
    std::this_thread::sleep_for(500ms);
    server.process().signal(signal);
    ASSERT_EQ(server.process().wait(30s), signal == SIGTERM ? 0 : 128 + signal) << server.errors();
  }
  {
    Store store(db, Store::Access::read_only);
    EXPECT_EQ(store.design_maps().request(1)->status, signal == SIGTERM ? "queued" : "running");
    EXPECT_FALSE(store.design_maps().map(1)) << "the stopped characterisation stored nothing";
  }
  granudamp::testing::Server again(dir, db);
  ASSERT_GT(again.port(), 0) << again.errors();
  const auto deadline = std::chrono::steady_clock::now() + 120s;
  while (std::chrono::steady_clock::now() < deadline && status_of_request(again) != "succeeded") {
    std::this_thread::sleep_for(50ms);
  }
  EXPECT_EQ(status_of_request(again), "succeeded") << again.errors();
  EXPECT_EQ(answer_of(again.client()->Get("/v1/maps/1")).doc()["points"].size(), 4u);
  again.process().signal(SIGTERM);
  EXPECT_EQ(again.process().wait(20s), 0) << again.errors();
}

TEST_F(DesignMaps, ACharacterisationStoppedBySigtermIsQueuedAgainAndTheNextServerFinishesIt) {
  stopped_characterisation_is_finished_by_the_next_server(dir_, SIGTERM);
}

TEST_F(DesignMaps, ACharacterisationWhoseServerIsKilledIsRequeuedAndFinishedByTheNextServer) {
  stopped_characterisation_is_finished_by_the_next_server(dir_, SIGKILL);
}

}  // namespace
