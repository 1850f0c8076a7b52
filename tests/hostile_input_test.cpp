// Input an attacker or a careless user sends: each case here once crashed the server,
// wrapped a number around or was silently dropped. The readers refuse it with the
// pointer of the field; the server answers a problem and keeps serving.
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "description_fixtures.hpp"
#include "engine/error.hpp"
#include "engine/io/files.hpp"
#include "engine/io/json_text.hpp"
#include "engine/io/scene_json.hpp"
#include "engine/simulate.hpp"
#include "sweeper/optimise/optimisation.hpp"
#include "sweeper/sweeps/sweep.hpp"
#include "temp_dir_fixture.hpp"

// After the engine headers: httplib.h includes <resolv.h>, whose macro _res breaks Eigen.
#include "serve_process.hpp"

namespace {

namespace fs = std::filesystem;
using granudamp::Error;
using nlohmann::json;
using namespace std::chrono_literals;
using granudamp::testing::raw_exchange;
using granudamp::testing::status_of;

const fs::path kExamples = fs::path(GRANUDAMP_SOURCE_DIR) / "examples";

// The pointer of the Error that `f` throws ("<none>" if it throws none).
template <class F>
std::string refused_at(F f) {
  try {
    f();
  } catch (const Error& e) {
    return e.pointer();
  }
  return "<none>";
}

std::string nested_arrays(int depth) {
  return std::string(static_cast<std::size_t>(depth), '[') +
         std::string(static_cast<std::size_t>(depth), ']');
}

json bare_scene() {
  return {{"kind", "damper"},
          {"excitation", {{"acceleration_m_s2", 1.0}, {"frequency_Hz", 230}}},
          {"granules", {{"count", 0}, {"restitution", 0.04}}}};
}

json bare_sweep() {
  return {{"name", "hostile"},
          {"scene", bare_scene()},
          {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", {100, 200}}}}}};
}

TEST(JsonReader, RefusesARepeatedKeyWithItsPointer) {
  EXPECT_EQ(refused_at([] { granudamp::io::read_json(R"({"a": [{"b": 1, "b": 2}]})", "t"); }),
            "/a/0/b");
}

TEST(JsonReader, RefusesNestingDeeperThanTheLimitAndReadsTheLimit) {
  EXPECT_NO_THROW(granudamp::io::read_json(nested_arrays(granudamp::io::kMaxJsonDepth), "t"));
  // 100,000 levels once overflowed the stack in dump(); now refused while read.
  EXPECT_EQ(refused_at([] { granudamp::io::read_json(nested_arrays(100000), "t"); }),
            "/0" + std::string([] {
              std::string s;
              for (int i = 1; i < granudamp::io::kMaxJsonDepth; ++i) s += "/0";
              return s;
            }()));
}

TEST(JsonReader, RefusesANumberBeyondADoubleNamingItsField) {
  EXPECT_EQ(refused_at([] { granudamp::io::read_json(R"({"x": {"y": 1e400}})", "t"); }), "/x/y");
  EXPECT_EQ(refused_at([] { granudamp::io::read_json(R"({"v": [1, 2, -1e400]})", "t"); }), "/v/2");
}

TEST(JsonReader, MalformedTextGivesLineAndColumn) {
  try {
    granudamp::io::read_json("{\n  \"a\": tru\n}", "doc.json");
    FAIL() << "accepted malformed JSON";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("doc.json at line 2"), std::string::npos) << e.what();
  }
}

TEST(CheckedInteger, RefusesFractionsInfinitiesAndOutOfRangeAndKeepsExactValues) {
  using granudamp::io::checked_integer;
  using granudamp::io::checked_unsigned;
  EXPECT_EQ(checked_integer(json(3.0), "/n", 1, 10), 3);
  EXPECT_EQ(checked_integer(json(10), "/n", 1, 10), 10);
  EXPECT_EQ(refused_at([] { checked_integer(json(1e300), "/n", 1, 10); }), "/n");
  EXPECT_EQ(refused_at([] { checked_integer(json(2.5), "/n", 1, 10); }), "/n");
  EXPECT_EQ(refused_at([] { checked_integer(json(11), "/n", 1, 10); }), "/n");
  EXPECT_EQ(refused_at([] { checked_integer(json(-1), "/n", 0, 10); }), "/n");
  EXPECT_EQ(refused_at([] { checked_integer(json(9.3e18), "/n", 0, INT64_MAX); }), "/n");
  EXPECT_EQ(refused_at([] { checked_integer(json("3"), "/n", 0, 10); }), "/n");
  EXPECT_EQ(checked_unsigned(json(18446744073709551615ull), "/s", UINT64_MAX), UINT64_MAX);
  EXPECT_EQ(refused_at([] { checked_unsigned(json(1.8446744073709552e19), "/s", UINT64_MAX); }),
            "/s");
  EXPECT_EQ(refused_at([] { checked_unsigned(json(-1), "/s", UINT64_MAX); }), "/s");
}

// A message echoes at most the first 100 code points of what was sent (engine/error.hpp),
// never cutting one in two, and says how long the whole was; a value of a megabyte that is
// not an integer is refused in a line, not a megabyte.
TEST(EchoedText, AMessageShowsTheFirstCodePointsOfALongValueAndItsSize) {
  using granudamp::echoed;
  EXPECT_EQ(echoed("granules.mass_kg"), "granules.mass_kg");
  const std::string hundred(100, 'x');
  EXPECT_EQ(echoed(hundred), hundred);
  EXPECT_EQ(echoed(hundred + "y"), hundred + "... (101 bytes)");
  std::string accents;
  for (int i = 0; i < 101; ++i) accents += "\xc3\xa9";  // U+00E9, two bytes each
  EXPECT_EQ(echoed(accents), accents.substr(0, 200) + "... (202 bytes)");

  const std::string big(1 << 20, 'x');
  try {
    granudamp::io::checked_integer(json(big), "/granules/count", 0, 10);
    ADD_FAILURE() << "a string taken as an integer";
  } catch (const granudamp::Error& e) {
    EXPECT_EQ(e.pointer(), "/granules/count");
    EXPECT_LT(std::string(e.what()).size(), 400u) << std::string(e.what()).substr(0, 400);
    EXPECT_NE(std::string(e.what()).find("... (1048578 bytes), which is not an integer from 0 "
                                         "to 10"),
              std::string::npos)
        << std::string(e.what()).substr(0, 400);
  }
}

TEST(HostileScene, ASeedBeyondExactDoublesIsRefusedNotStoredAsAnotherNumber) {
  json scene = bare_scene();
  scene["numerics"] = {{"seed", 1.8e19}};
  EXPECT_EQ(refused_at([&] { granudamp::io::parse_scene(scene.dump()); }), "/numerics/seed");
  scene["numerics"]["seed"] = granudamp::io::kMaxSeed;
  const granudamp::Scene read = granudamp::io::parse_scene(scene.dump());
  EXPECT_EQ(std::get<granudamp::DamperScene>(read).numerics.seed, granudamp::io::kMaxSeed);
}

TEST(HostileScene, AnOverrideOfAHugeOrDeepValueIsRefusedWithItsField) {
  const std::string text = bare_scene().dump();
  EXPECT_EQ(refused_at([&] {
              granudamp::io::parse_scene(text,
                                         {granudamp::io::parse_override("granules.count=1e300")});
            }),
            "/granules/count");
  EXPECT_EQ(refused_at([&] {
              granudamp::io::parse_scene(
                  text, {granudamp::io::parse_override("excitation.frequency_Hz=1e400")});
            }),
            "/excitation/frequency_Hz");
  EXPECT_NE(refused_at([&] {
              granudamp::io::parse_scene(
                  text, {granudamp::io::parse_override("description=" + nested_arrays(100000))});
            }),
            "<none>");
}

// 1e300 kg (or a density of 1e-300) once overflowed the granule count to 0: the job ran
// as the bare link and "succeeded".
TEST(HostileScene, AGranuleCountNoIntegerHoldsIsRefusedNotRunAsTheBareLink) {
  json scene = bare_scene();
  scene["granules"] = {{"mass_kg", 1e300}, {"restitution", 0.04}};
  const granudamp::Scene huge = granudamp::io::parse_scene(scene.dump());
  EXPECT_EQ(refused_at([&] { granudamp::check_runnable(std::get<granudamp::DamperScene>(huge)); }),
            "/granules/mass_kg");
  scene["granules"] = {{"mass_kg", 1.0}, {"density_kg_m3", 1e-300}, {"restitution", 0.04}};
  const granudamp::Scene light = granudamp::io::parse_scene(scene.dump());
  EXPECT_EQ(refused_at([&] { granudamp::check_runnable(std::get<granudamp::DamperScene>(light)); }),
            "/granules/density_kg_m3");
}

class PackingFile : public granudamp::testing::TempDirTest {
 protected:
  PackingFile() : TempDirTest("granudamp_packing_", "unused.sqlite") {}
  granudamp::DamperScene scene_with(const std::string& lines) {
    const fs::path file = dir_ / "pack.csv";
    std::ofstream(file) << lines;
    json scene = granudamp::testing::packing_file_scene(file);
    return std::get<granudamp::DamperScene>(granudamp::io::parse_scene(scene.dump()));
  }
};

TEST_F(PackingFile, ALineThatDoesNotParseIsRefusedWithItsNumberNotDropped) {
  for (const std::string bad :
       {"0,0,0.01,nan", "0 0 0.01", "0,0,0.01,0.003,1,2", "0,0,x,0.003", "0,0,0.01,inf"}) {
    const granudamp::DamperScene s =
        scene_with("x,y,z,radius\n0,-0.016,0.004,0.003\n" + bad + "\n");
    try {
      granudamp::run_damper(s);
      ADD_FAILURE() << "ran with the line " << bad;
    } catch (const Error& e) {
      EXPECT_EQ(e.pointer(), "/granules/packing_file");
      EXPECT_NE(std::string(e.what()).find("pack.csv:3"), std::string::npos) << e.what();
    }
  }
}

TEST(HostileSweep, HugeCountsAreRefusedWithTheirFieldBeforeAnythingIsExpanded) {
  json sweep = bare_sweep();
  sweep["axes"] = {
      {{"path", "excitation.frequency_Hz"}, {"start", 80}, {"stop", 100}, {"num", 1e300}}};
  EXPECT_EQ(refused_at([&] { granudamp::sweeper::parse_sweep(sweep.dump(), "."); }), "/axes/0/num");
  sweep = bare_sweep();
  sweep["repeats"] = 1e300;
  EXPECT_EQ(refused_at([&] { granudamp::sweeper::parse_sweep(sweep.dump(), "."); }), "/repeats");
  sweep = bare_sweep();
  sweep["max_jobs"] = 1e300;
  EXPECT_EQ(refused_at([&] { granudamp::sweeper::parse_sweep(sweep.dump(), "."); }), "/max_jobs");
  // The last repeat's seed must be one the store keeps exactly.
  sweep = bare_sweep();
  sweep["scene"]["numerics"] = {{"seed", granudamp::io::kMaxSeed}};
  sweep["repeats"] = 2;
  EXPECT_EQ(refused_at([&] {
              granudamp::sweeper::expand(granudamp::sweeper::parse_sweep(sweep.dump(), "."));
            }),
            "/repeats");
}

TEST(HostileSweep, RepeatedKeysAndDeepNestingAreRefusedAsInvalidDescriptions) {
  const std::string repeated = R"({"name": "a", "name": "b", "scene": {"kind": "damper"}})";
  EXPECT_THROW(granudamp::sweeper::parse_sweep(repeated, "."),
               granudamp::sweeper::InvalidDescription);
  EXPECT_EQ(refused_at([&] { granudamp::sweeper::parse_sweep(repeated, "."); }), "/name");
  const std::string deep = R"({"name": "a", "scene": )" + nested_arrays(100000) + "}";
  EXPECT_THROW(granudamp::sweeper::parse_sweep(deep, "."), granudamp::sweeper::InvalidDescription);
  EXPECT_THROW(granudamp::sweeper::parse_optimisation(deep, "."),
               granudamp::sweeper::InvalidDescription);
}

// ---------------------------------------------------------------------------------------
// Over HTTP, against a real server.

class HostileHttp : public granudamp::testing::TempDirTest {
 protected:
  HostileHttp() : TempDirTest("granudamp_hostile_", "hostile.sqlite") {}
  void SetUp() override {
    TempDirTest::SetUp();
    server_ = std::make_unique<granudamp::testing::Server>(dir_, db_);
    ASSERT_GT(server_->port(), 0) << server_->errors();
  }
  void TearDown() override {
    if (server_) {
      server_->process().signal(SIGTERM);
      EXPECT_EQ(server_->process().wait(20s), 0) << server_->errors();
    }
    server_.reset();
    TempDirTest::TearDown();
  }
  std::string post(const std::string& path, const std::string& body) {
    return raw_exchange(server_->port(), "POST " + path +
                                             " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
                                             "Content-Type: application/json\r\nContent-Length: " +
                                             std::to_string(body.size()) + "\r\n\r\n" + body);
  }
  // The answer is a problem document with `status` whose errors name `pointer`.
  static void expect_problem(const std::string& answer, int status, const std::string& pointer) {
    ASSERT_EQ(status_of(answer), status) << answer.substr(0, 2000);
    EXPECT_NE(answer.find("application/problem+json"), std::string::npos);
    EXPECT_EQ(answer.find("EXCEPTION_WHAT"), std::string::npos) << answer;
    const json problem = json::parse(answer.substr(answer.find("\r\n\r\n") + 4));
    EXPECT_EQ(problem["status"], status);
    if (pointer.empty()) return;
    bool named = false;
    for (const json& e : problem.value("errors", json::array())) named |= e["pointer"] == pointer;
    EXPECT_TRUE(named) << problem.dump(2);
  }
  void expect_still_serving() {
    const std::string health = raw_exchange(
        server_->port(), "GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(status_of(health), 200) << "the server stopped answering: " << server_->errors();
  }
  std::unique_ptr<granudamp::testing::Server> server_;
};

TEST_F(HostileHttp, APathOfInvalidUtf8IsANotFoundProblemNotACrash) {
  const std::string answer = raw_exchange(
      server_->port(), "GET /%FF%FE HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  expect_problem(answer, 404, "");
  expect_still_serving();
}

TEST_F(HostileHttp, AnAcceptHeaderOfInvalidUtf8IsRefusedWithoutTheExceptionText) {
  // A job to ask the series of: a bare run.
  const std::string run = post("/v1/runs", bare_scene().dump());
  ASSERT_EQ(status_of(run), 201) << run;
  const std::string answer =
      raw_exchange(server_->port(),
                   "GET /v1/jobs/1/series HTTP/1.1\r\nHost: 127.0.0.1\r\nAccept: "
                   "text/\xff\xfe\r\nConnection: close\r\n\r\n");
  EXPECT_NE(status_of(answer), 500) << answer;
  EXPECT_EQ(answer.find("EXCEPTION_WHAT"), std::string::npos) << answer;
  EXPECT_EQ(answer.find("type_error"), std::string::npos) << answer;
  expect_still_serving();
}

TEST_F(HostileHttp, DeepNestingIsRefusedOnEveryPostRoute) {
  for (const std::string route : {"/v1/sweeps", "/v1/optimisations", "/v1/runs"}) {
    expect_problem(post(route, R"({"name": "x", "scene": )" + nested_arrays(100000) + "}"), 400,
                   "");
  }
  expect_still_serving();
}

TEST_F(HostileHttp, HugeCountsAndNumbersBeyondADoubleAreBadRequestsNamingTheField) {
  json sweep = bare_sweep();
  sweep["axes"] = {
      {{"path", "excitation.frequency_Hz"}, {"start", 80}, {"stop", 100}, {"num", 1e300}}};
  expect_problem(post("/v1/sweeps", sweep.dump()), 400, "/axes/0/num");
  sweep = bare_sweep();
  sweep["repeats"] = 1e300;
  expect_problem(post("/v1/sweeps", sweep.dump()), 400, "/repeats");
  std::string text = bare_sweep().dump();
  text.replace(text.find("230"), 3, "1e400");
  expect_problem(post("/v1/sweeps", text), 400, "/scene/excitation/frequency_Hz");
  json heavy = bare_scene();
  heavy["granules"] = {{"mass_kg", 1e300}, {"restitution", 0.04}};
  expect_problem(post("/v1/runs", heavy.dump()), 422, "/granules/mass_kg");
  expect_still_serving();
}

// 337 bytes asking for 1,000,000 jobs once grew the server by hundreds of MB before
// anything was stored: the server's own cap (10,000) is checked before expanding.
TEST_F(HostileHttp, ASweepOverTheServersJobCapIs413BeforeItIsExpanded) {
  json sweep = bare_sweep();
  sweep["max_jobs"] = 1000000;
  sweep["axes"] = {
      {{"path", "excitation.frequency_Hz"}, {"start", 80}, {"stop", 315}, {"num", 1000}},
      {{"path", "excitation.acceleration_m_s2"}, {"start", 0.5}, {"stop", 2}, {"num", 1000}}};
  expect_problem(post("/v1/sweeps", sweep.dump()), 413, "/max_jobs");
  sweep.erase("max_jobs");
  expect_problem(post("/v1/sweeps", sweep.dump()), 413, "/axes");
  expect_still_serving();
}

TEST_F(HostileHttp, RepeatedKeysAreRefusedAsTheCommandLineRefusesThem) {
  const std::string text = R"({"name": "a", "name": "b", "scene": {"kind": "damper"}})";
  expect_problem(post("/v1/sweeps", text), 400, "/name");
  expect_problem(post("/v1/runs", R"({"kind": "damper", "kind": "damper"})"), 400, "/kind");
}

}  // namespace

// A file name longer than the system takes (NAME_MAX 255 on Linux) made
// std::filesystem::is_regular_file throw filesystem_error past every caller, which ended the
// process (found by Fuzz.sweep_reader). Such a name is a file that is not there: refused at
// its field, the name cut in the message (engine/error.hpp echoed).
TEST(HostilePaths, AFileNameTooLongForTheSystemIsRefusedAtItsField) {
  const std::string name(4000, 'x');
  const auto refused_at = [](auto&& read) {
    try {
      read();
    } catch (const granudamp::Error& e) {
      EXPECT_LT(std::string(e.what()).size(), 1000u) << "the name is echoed cut";
      return e.pointer();
    }
    return std::string("accepted");
  };
  const nlohmann::json sweep = {{"name", "long"}, {"scene", name}};
  EXPECT_EQ(refused_at([&] { granudamp::sweeper::parse_sweep(sweep.dump(), "/tmp"); }), "/scene");
  EXPECT_EQ(refused_at([&] { granudamp::io::read_text("/tmp/" + name, "scene file"); }), "");
}
