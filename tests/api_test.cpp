// The HTTP API against a real `granudamp serve` process on an ephemeral loopback port,
// with cpp-httplib's client: every endpoint and error answer, idempotency, pagination,
// tokens, cancellation, SIGTERM and SIGKILL restarts, the OpenAPI description against
// the routes served, and a 32-client load that must lose or duplicate no job.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "description_fixtures.hpp"
#include "process.hpp"
#include "results/store.hpp"
#include "serve_process.hpp"
#include "server/api_server.hpp"
#include "stall_guard.hpp"
#include "temp_dir_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;
using granudamp::testing::Answer;
using granudamp::testing::answer_of;
using granudamp::testing::Process;
using granudamp::testing::Server;

const fs::path kQuick = fs::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes" / "quick.json";

json quick_scene() {
  std::ifstream in(kQuick);
  return json::parse(in);
}

// A scene without granules: the closed form answers it in well under a millisecond.
json bare_scene(double frequency_Hz) {
  return {{"kind", "damper"},
          {"excitation", {{"acceleration_m_s2", 1.0}, {"frequency_Hz", frequency_Hz}}},
          {"granules", {{"count", 0}, {"restitution", 0.04}}}};
}

json bare_sweep(const std::string& name, const std::vector<double>& frequencies_Hz) {
  return {{"name", name},
          {"scene", bare_scene(230)},
          {"axes", {{{"path", "excitation.frequency_Hz"}, {"values", frequencies_Hz}}}}};
}

// Four granules of quick.json for `duration_s` of excitation: a real DEM job, about 1.2 s
// of one core per simulated second (0.6 s for 0.5 s, measured 2026-12-16 once the engine
// stopped opening an OpenMP region per loop; before that, ten times more).
json dem_sweep(const std::string& name, double duration_s, const std::vector<double>& accelerations) {
  return {{"name", name},
          {"scene", quick_scene()},
          {"set", granudamp::testing::tiny_dem_set(duration_s)},
          {"axes", {{{"path", "excitation.acceleration_m_s2"}, {"values", accelerations}}}}};
}

class Api : public granudamp::testing::TempDirTest {
 protected:
  Api() : TempDirTest("granudamp_api_", "api.sqlite") {}
  void SetUp() override {
    TempDirTest::SetUp();
    server_ = std::make_unique<Server>(dir_, db_);
    ASSERT_GT(server_->port(), 0) << server_->errors();
    http_ = server_->client();
  }
  void TearDown() override {
    if (server_) server_->process().signal(SIGTERM);
    if (server_) server_->process().wait(20s);
    http_.reset();
    server_.reset();
    TempDirTest::TearDown();
  }

  Answer get(const std::string& path, const httplib::Headers& headers = {}) {
    return answer_of(http_->Get(path.c_str(), headers));
  }
  Answer post(const std::string& path, const std::string& body, const httplib::Headers& headers = {}) {
    return answer_of(http_->Post(path.c_str(), headers, body, "application/json"));
  }
  Answer post(const std::string& path, const json& body, const httplib::Headers& headers = {}) {
    return post(path, body.dump(), headers);
  }

  // Polls GET `path` until `done` holds of its document (at most `timeout`, a stall guard:
  // ten times that under the address sanitizer, tests/stall_guard.hpp).
  json wait_for(const std::string& path, const std::function<bool(const json&)>& done,
                std::chrono::seconds timeout = 60s) {
    const auto deadline = Clock::now() + granudamp::testing::stall_guard(timeout);
    json doc;
    while (Clock::now() < deadline) {
      const Answer a = get(path);
      if (a.status == 200) {
        doc = a.doc();
        if (done(doc)) return doc;
      }
      std::this_thread::sleep_for(50ms);
    }
    ADD_FAILURE() << "timed out waiting on " << path << ": " << doc.dump();
    return doc;
  }
  json wait_until_finished(std::int64_t sweep_id, std::chrono::seconds timeout = 60s) {
    return wait_for("/v1/sweeps/" + std::to_string(sweep_id), [](const json& s) {
      return s["counts"]["queued"] == 0 && s["counts"]["running"] == 0;
    }, timeout);
  }

  // Asserts a problem answer: status, media type and (if given) the pointer of an error.
  void expect_problem(const Answer& a, int status, const std::string& pointer = "",
                      const std::string& mentions = "") {
    EXPECT_EQ(a.status, status) << a.body;
    EXPECT_EQ(a.content_type, "application/problem+json") << a.body;
    if (a.status != status || a.content_type != "application/problem+json") return;
    const json p = a.doc();
    EXPECT_EQ(p["status"], status);
    EXPECT_TRUE(p["type"].get<std::string>().rfind("urn:granudamp:problem:", 0) == 0) << a.body;
    EXPECT_FALSE(p["detail"].get<std::string>().empty());
    if (!pointer.empty()) {
      bool found = false;
      for (const json& e : p.value("errors", json::array())) {
        found = found || e.value("pointer", "") == pointer || e.value("parameter", "") == pointer;
      }
      EXPECT_TRUE(found) << "no error at " << pointer << ": " << a.body;
    }
    if (!mentions.empty()) {
      EXPECT_NE(a.body.find(mentions), std::string::npos) << a.body;
    }
  }

  std::unique_ptr<Server> server_;
  std::unique_ptr<httplib::Client> http_;
};

TEST_F(Api, HealthAnswersWithTheVersions) {
  const Answer a = get("/v1/health");
  ASSERT_EQ(a.status, 200) << a.body;
  EXPECT_EQ(a.content_type, "application/json");
  EXPECT_EQ(a.doc()["status"], "ok");
  EXPECT_EQ(a.doc()["schema_version"], granudamp::results::Store::schema_version());
}

TEST_F(Api, ASubmittedSweepRunsAndItsResultsCanBeFilteredAsJsonAndCsv) {
  const Answer created = post("/v1/sweeps", bare_sweep("bare", {100, 200, 300}));
  ASSERT_EQ(created.status, 201) << created.body;
  const json sweep = created.doc();
  EXPECT_EQ(created.location, "/v1/sweeps/" + std::to_string(sweep["id"].get<int>()));
  EXPECT_EQ(sweep["counts"]["total"], 3);
  const json done = wait_until_finished(sweep["id"]);
  EXPECT_EQ(done["status"], "succeeded");
  EXPECT_EQ(done["counts"]["succeeded"], 3);
  EXPECT_DOUBLE_EQ(done["progress"].get<double>(), 1.0);
  EXPECT_EQ(done["eta_s"], 0.0);

  const std::string results = "/v1/results?sweep=" + std::to_string(sweep["id"].get<int>());
  const json table = get(results).doc();
  ASSERT_EQ(table["rows"].size(), 3u) << table.dump();
  for (const json& row : table["rows"]) {
    // Without granules the damper is the bare link: no damping effect, exactly.
    EXPECT_EQ(row["damping_effect_dB"], 0.0);
    EXPECT_EQ(row["transmissibility_dB"], row["bare_transmissibility_dB"]);
  }
  // A sweep over frequency carries its band's peaks: without granules all three are the
  // bare link's closed form, so each is the largest row's value, at that row's frequency.
  ASSERT_EQ(table["band_peaks"].size(), 1u) << table.dump();
  const json& peak = table["band_peaks"][0];
  EXPECT_EQ(peak["frequencies"], 3);
  EXPECT_EQ(peak["band_start_Hz"], 100);
  EXPECT_EQ(peak["band_stop_Hz"], 300);
  const json* highest = &table["rows"][0];
  for (const json& row : table["rows"]) {
    if (row["bare_transmissibility_dB"] > (*highest)["bare_transmissibility_dB"]) highest = &row;
  }
  for (const char* name :
       {"transmissibility_dB", "bare_transmissibility_dB", "rigid_mass_transmissibility_dB"}) {
    EXPECT_EQ(peak[name]["value_dB"], (*highest)["bare_transmissibility_dB"]) << name;
    EXPECT_EQ(peak[name]["frequency_Hz"], (*highest)["excitation_frequency_Hz"]) << name;
  }
  const json one = get(results + "&excitation_frequency_Hz=200").doc();
  ASSERT_EQ(one["rows"].size(), 1u);
  EXPECT_EQ(one["rows"][0]["excitation_frequency_Hz"], 200);
  EXPECT_EQ(get(results + "&excitation_frequency_Hz=150..300").doc()["rows"].size(), 2u);
  EXPECT_EQ(get(results + "&excitation_frequency_Hz=..100").doc()["rows"].size(), 1u);

  const Answer csv = get(results + "&format=csv");
  ASSERT_EQ(csv.status, 200);
  EXPECT_EQ(csv.content_type, "text/csv");
  EXPECT_EQ(csv.body.rfind("job_id,sweep_id,status", 0), 0u) << csv.body;
  EXPECT_EQ(std::count(csv.body.begin(), csv.body.end(), '\n'), 4) << "a header and 3 rows";

  expect_problem(get(results + "&format=xml"), 400, "format");
  expect_problem(get(results + "&colour=red"), 400, "colour", "damping_effect_dB");
}

TEST_F(Api, TheSameDescriptionAgainIsTheSameSweepAndQueuesNothingNew) {
  const Answer first = post("/v1/sweeps", bare_sweep("again", {100, 200}));
  ASSERT_EQ(first.status, 201) << first.body;
  const Answer second = post("/v1/sweeps", bare_sweep("again", {100, 200}));
  EXPECT_EQ(second.status, 200) << second.body;
  EXPECT_EQ(second.doc()["id"], first.doc()["id"]);
  EXPECT_EQ(get("/v1/jobs").doc()["jobs"].size(), 2u);
}

// POST /v1/sweeps?dry_run=true: the planner's estimate (sweeper/planning/plan_estimate.hpp) for
// the description, checked as a real submission is, and nothing stored.
TEST_F(Api, ADryRunAnswersWithTheEstimateAndStoresNothing) {
  const Answer a = post("/v1/sweeps?dry_run=true", dem_sweep("dry", 0.01, {1.0, 2.0}));
  ASSERT_EQ(a.status, 200) << a.body;
  const json e = a.doc();
  EXPECT_EQ(e["kind"], "sweep");
  EXPECT_EQ(e["job_count"], 2);
  ASSERT_EQ(e["jobs"].size(), 2u);
  EXPECT_EQ(e["jobs"][0]["granules"], 4);
  EXPECT_GT(e["predicted_cpu_s"].get<double>(), 0);
  EXPECT_DOUBLE_EQ(e["predicted_cpu_s"].get<double>(),
                   e["jobs"][0]["predicted_cpu_s"].get<double>() +
                       e["jobs"][1]["predicted_cpu_s"].get<double>());
  EXPECT_EQ(get("/v1/sweeps").doc()["sweeps"].size(), 0u) << "a dry run stores nothing";
  EXPECT_EQ(get("/v1/jobs").doc()["jobs"].size(), 0u);
  // A description a real submission would refuse is refused the same way.
  json bad = dem_sweep("dry", 0.01, {1.0});
  bad["axes"][0]["path"] = "granules.mas_kg";
  expect_problem(post("/v1/sweeps?dry_run=true", bad), 422, "/axes/0/path");
}

TEST_F(Api, AnIdempotencyKeyReplaysTheFirstAnswerAndRefusesAnotherBody) {
  const httplib::Headers key = {{"Idempotency-Key", "k-1"}};
  const Answer first = post("/v1/sweeps", bare_sweep("idem", {100}), key);
  ASSERT_EQ(first.status, 201) << first.body;
  const Answer repeat = post("/v1/sweeps", bare_sweep("idem", {100}), key);
  EXPECT_EQ(repeat.status, 201) << "the first answer, status included";
  EXPECT_EQ(repeat.body, first.body);
  EXPECT_EQ(repeat.location, first.location);
  EXPECT_EQ(repeat.headers.count("Idempotent-Replayed"), 1u);
  expect_problem(post("/v1/sweeps", bare_sweep("other", {100}), key), 422, "", "k-1");
  const json sweeps = get("/v1/sweeps").doc()["sweeps"];
  ASSERT_EQ(sweeps.size(), 1u) << "the refused request created nothing: " << sweeps.dump();
  // The key is per route: the same key on /v1/runs is a new request.
  EXPECT_EQ(post("/v1/runs", bare_scene(120), key).status, 201);
}

TEST_F(Api, RejectionsAreProblemsWithPointersAndQueueNothing) {
  expect_problem(post("/v1/sweeps", std::string("{\"name\": ")), 400, "");
  json unknown_field = bare_sweep("x", {100});
  unknown_field["scene"]["granules"]["colour"] = "grey";
  expect_problem(post("/v1/sweeps", unknown_field), 400, "/scene/granules/colour",
                 "friction_granule");
  json no_name = bare_sweep("x", {100});
  no_name.erase("name");
  expect_problem(post("/v1/sweeps", no_name), 400, "");
  json bad_axis = bare_sweep("x", {100});
  bad_axis["axes"][0]["path"] = "excitation.frequency_hz";
  expect_problem(post("/v1/sweeps", bad_axis), 422, "/axes/0/path", "frequency_Hz");
  // 1e-4 s is far above the stability bound of lead granules (~2e-6 s).
  json unstable = dem_sweep("x", 0.01, {1.0});
  unstable["set"]["numerics.time_step_s"] = 1e-4;
  expect_problem(post("/v1/sweeps", unstable), 422, "/set/numerics.time_step_s", "stability bound");
  // quick.json's lattice holds 1,551 granules of 6 mm: 20,000 do not fit.
  json crowded = dem_sweep("x", 0.01, {1.0});
  crowded["set"]["granules.count"] = 20000;
  expect_problem(post("/v1/sweeps", crowded), 422, "/set/granules.count", "do not fit");
  json file_scene = bare_sweep("x", {100});
  file_scene["scene"] = kQuick.string();
  expect_problem(post("/v1/sweeps", file_scene), 422, "/scene", "inline");
  // 200 x 100 points is over the default limit of 10,000 jobs.
  json large = bare_sweep("x", {100});
  large["axes"] = {{{"path", "excitation.frequency_Hz"}, {"start", 80}, {"stop", 315}, {"num", 200}},
                   {{"path", "excitation.acceleration_m_s2"}, {"start", 0.5}, {"stop", 2}, {"num", 100}}};
  expect_problem(post("/v1/sweeps", large), 413, "/axes", "10000");
  // The server takes bodies up to 4 MiB.
  expect_problem(post("/v1/sweeps", std::string(5 << 20, ' ')), 413);
  expect_problem(post("/v1/runs", std::string("[1, 2]")), 400);
  json bad_run = bare_scene(100);
  bad_run["granules"]["restitution"] = 2;
  expect_problem(post("/v1/runs", bad_run), 400, "/granules/restitution");

  EXPECT_EQ(get("/v1/sweeps").doc()["sweeps"].size(), 0u) << "nothing half-queued";
  EXPECT_EQ(get("/v1/jobs").doc()["jobs"].size(), 0u);
  EXPECT_EQ(granudamp::results::Store(db_).queue().counts(0).total(), 0);
}

TEST_F(Api, AnExcitationShorterThanItsMeasurementWindowIsRefusedAndQueuesNothing) {
  // Two cycles at 230 Hz are 8.7 ms (T = 1/f): 5 ms of excitation cannot hold them.
  expect_problem(post("/v1/sweeps", dem_sweep("short", 0.005, {1.0})), 422,
                 "/set/numerics.duration_s", "shorter than the measurement window");
  json run = quick_scene();
  run["granules"].erase("fill_ratio");
  run["granules"]["count"] = 4;
  run["numerics"]["duration_s"] = 0.005;
  run["numerics"]["steady_state_cycles"] = 2;
  expect_problem(post("/v1/runs", run), 422, "/numerics/duration_s",
                 "shorter than the measurement window");
  EXPECT_EQ(granudamp::results::Store(db_).queue().counts(0).total(), 0) << "nothing queued";
}

TEST_F(Api, UnknownIdsRoutesAndMethodsAreProblems) {
  expect_problem(get("/v1/sweeps/999"), 404);
  expect_problem(get("/v1/sweeps/abc"), 404, "", "abc");
  expect_problem(get("/v1/jobs/999"), 404);
  expect_problem(get("/v1/jobs/999/series"), 404);
  expect_problem(get("/v1/jobs?sweep=999"), 404);
  expect_problem(get("/v1/jobs?sweep=x"), 400, "sweep");
  expect_problem(get("/v1/schemas/nothing"), 404, "", "sweep");
  expect_problem(post("/v1/sweeps/999/cancel", std::string()), 404);
  expect_problem(get("/v1/nowhere"), 404);
  const Answer wrong_method = answer_of(http_->Delete("/v1/sweeps"));
  expect_problem(wrong_method, 405);
  EXPECT_NE(wrong_method.headers.find("Allow"), wrong_method.headers.end());
}

// What curl -X POST without -d sends: no Content-Length. Written on a raw socket, as
// cpp-httplib's client always sends one.
TEST_F(Api, APostWithoutContentLengthIsAskedForIt) {
  const int sock = socket(AF_INET, SOCK_STREAM, 0);
  ASSERT_GE(sock, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(server_->port()));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(connect(sock, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  const std::string request = "POST /v1/sweeps/1/cancel HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
  ASSERT_EQ(send(sock, request.data(), request.size(), 0), static_cast<ssize_t>(request.size()));
  timeval timeout{5, 0};
  setsockopt(sock, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  char buffer[4096] = {};
  const ssize_t got = recv(sock, buffer, sizeof buffer - 1, 0);
  close(sock);
  ASSERT_GT(got, 0) << "no answer within 5 s";
  const std::string answer(buffer, static_cast<std::size_t>(got));
  EXPECT_EQ(answer.rfind("HTTP/1.1 411", 0), 0u) << answer;
  EXPECT_NE(answer.find("application/problem+json"), std::string::npos) << answer;
}

TEST_F(Api, JobsArePagedWithOpaqueTokensAndFilteredByStatus) {
  std::vector<int> created;
  for (int i = 0; i < 5; ++i) {
    const Answer a = post("/v1/runs", bare_scene(100 + i));
    ASSERT_EQ(a.status, 201) << a.body;
    created.push_back(a.doc()["id"]);
    EXPECT_EQ(a.location, "/v1/jobs/" + std::to_string(created.back()));
  }
  std::vector<int> seen;
  std::string path = "/v1/jobs?page_size=2";
  for (int pages = 0; pages < 10; ++pages) {
    const json page = get(path).doc();
    EXPECT_LE(page["jobs"].size(), 2u);
    for (const json& job : page["jobs"]) seen.push_back(job["id"]);
    if (page["next_page_token"].is_null()) break;
    path = "/v1/jobs?page_size=2&page_token=" + page["next_page_token"].get<std::string>();
  }
  EXPECT_EQ(seen, created) << "every job once, in order";
  wait_for("/v1/jobs?status=succeeded", [](const json& p) { return p["jobs"].size() == 5; });
  EXPECT_EQ(get("/v1/sweeps?page_size=3").doc()["sweeps"].size(), 3u);
  expect_problem(get("/v1/jobs?page_size=0"), 400, "page_size");
  expect_problem(get("/v1/jobs?page_size=1001"), 400, "page_size");
  expect_problem(get("/v1/jobs?page_token=bogus"), 400, "page_token");
  expect_problem(get("/v1/jobs?status=finished"), 400, "status", "succeeded");
}

TEST_F(Api, AJobShowsItsSceneResultAndSeriesAsCsvOrJson) {
  const json sweep = post("/v1/sweeps", dem_sweep("series", 0.01, {1.0})).doc();
  wait_until_finished(sweep["id"]);
  const json jobs = get("/v1/jobs?sweep=" + std::to_string(sweep["id"].get<int>())).doc()["jobs"];
  ASSERT_EQ(jobs.size(), 1u);
  const std::string job = "/v1/jobs/" + std::to_string(jobs[0]["id"].get<int>());
  const json detail = get(job).doc();
  ASSERT_EQ(detail["status"], "succeeded") << detail.dump();
  EXPECT_EQ(detail["scene"]["granules"]["count"], 4);
  EXPECT_EQ(detail["result"]["granule_count"], 4);
  EXPECT_GT(detail["started_unix_s"].get<double>(), 0);

  const Answer csv = get(job + "/series", {{"Accept", "text/csv"}});
  ASSERT_EQ(csv.status, 200) << csv.body;
  EXPECT_EQ(csv.content_type, "text/csv");
  EXPECT_EQ(csv.body.rfind("t_s,z1_m,z2_m,floor_force_N,ceiling_force_N,wall_force_N", 0), 0u);
  const Answer as_json = get(job + "/series", {{"Accept", "application/json"}});
  ASSERT_EQ(as_json.status, 200);
  const json series = as_json.doc();
  const std::size_t samples = series["samples"];
  EXPECT_GT(samples, 10u);
  EXPECT_EQ(series["series"]["wall_force_N"].size(), samples);
  EXPECT_EQ(static_cast<std::size_t>(std::count(csv.body.begin(), csv.body.end(), '\n')),
            samples + 1)
      << "the CSV has the same samples, after its header";
  expect_problem(get(job + "/series", {{"Accept", "image/png"}}), 406);
}

TEST_F(Api, CancellingStopsRunningJobsAndAFinishedSweepCannotBeCancelled) {
  // Each job simulates 20 s: far longer than the test waits.
  const json sweep = post("/v1/sweeps", dem_sweep("long", 20.0, {0.5, 1.0, 2.0})).doc();
  const std::string path = "/v1/sweeps/" + std::to_string(sweep["id"].get<int>());
  wait_for(path, [](const json& s) { return s["counts"]["running"] == 1; });
  const auto asked = Clock::now();
  const Answer cancelled = post(path + "/cancel", std::string());
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  EXPECT_EQ(cancelled.doc()["status"], "cancelled");
  EXPECT_EQ(cancelled.doc()["counts"]["cancelled"], 3);
  // The worker's engine stops within a second: the pool then takes the next job.
  const Answer next = post("/v1/runs", bare_scene(111));
  ASSERT_EQ(next.status, 201);
  wait_for(next.location, [](const json& j) { return j["status"] == "succeeded"; }, 10s);
  EXPECT_LT(Clock::now() - asked, 3s) << "the cancelled job held the only worker";
  EXPECT_EQ(post(path + "/cancel", std::string()).status, 200) << "cancelled already: no change";

  const json bare = post("/v1/sweeps", bare_sweep("done", {100})).doc();
  wait_until_finished(bare["id"]);
  expect_problem(post("/v1/sweeps/" + std::to_string(bare["id"].get<int>()) + "/cancel",
                      std::string()),
                 409);
}

// The closed-form bare link: the resonant mass k / w^2 maximises the transmissibility.
json bare_optimisation(const std::string& algorithm, int budget) {
  return {{"name", "bare-" + algorithm},
          {"scene", bare_scene(230)},
          {"variables", {{{"path", "link.mass_kg"}, {"lower", 5}, {"upper", 50}}}},
          {"objective", {{"quantity", "bare_transmissibility_dB"}, {"goal", "maximise"}}},
          {"algorithm", algorithm},
          {"max_evaluations", budget}};
}

// POST /v1/optimisations?dry_run=true: the plan per rung (sweeper::plan_rungs) of a
// two-fidelity optimisation, checked as a real submission is, and nothing stored.
TEST_F(Api, AnOptimisationDryRunAnswersWithItsPlanPerRungAndStoresNothing) {
  json d = {{"name", "dry ladder"},
            {"scene", quick_scene()},
            {"set", granudamp::testing::tiny_dem_set(0.02)},
            {"variables", {{{"path", "granules.friction_wall"}, {"lower", 0.1}, {"upper", 0.6}}}},
            {"objective", {{"quantity", "damping_effect_dB"}, {"goal", "maximise"}}},
            {"fidelities",
             {{{"name", "short"}, {"set", {{"numerics.duration_s", 0.01}}}},
              {{"name", "long"}, {"set", {{"numerics.duration_s", 0.02}}}}}},
            {"max_evaluations", 12}};
  const Answer a = post("/v1/optimisations?dry_run=true", d);
  ASSERT_EQ(a.status, 200) << a.body;
  const json e = a.doc();
  EXPECT_EQ(e["kind"], "optimisation");
  // The base scene, the grid of floor(12 / 2) = 6 at "short", ceil(6 / 3) = 2 promoted to
  // "long", and at most 12 - 6 - 2 = 4 polished there.
  ASSERT_EQ(e["rungs"].size(), 4u) << e.dump();
  EXPECT_EQ(e["rungs"][1]["name"], "grid at short");
  EXPECT_EQ(e["rungs"][1]["evaluations"], 6);
  EXPECT_EQ(e["rungs"][2]["evaluations"], 2);
  EXPECT_EQ(e["rungs"][3]["evaluations"], 4);
  double wall_s = 0;
  for (const json& r : e["rungs"]) wall_s += r["predicted_wall_s"].get<double>();
  EXPECT_DOUBLE_EQ(e["predicted_wall_s"].get<double>(), wall_s);
  EXPECT_GE(e["workers"].get<int>(), 1);
  EXPECT_EQ(get("/v1/optimisations").doc()["optimisations"].size(), 0u) << "a dry run stores nothing";
  EXPECT_EQ(get("/v1/jobs").doc()["jobs"].size(), 0u);
  d["fidelities"][0]["set"] = {{"granules.friction_wall", 0.3}};
  expect_problem(post("/v1/optimisations?dry_run=true", d), 422,
                 "/fidelities/0/set/granules.friction_wall");
}

TEST_F(Api, AnOptimisationRunsOnTheServerAndItsHistoryIsServed) {
  const Answer created = post("/v1/optimisations", bare_optimisation("LN_SBPLX", 40));
  ASSERT_EQ(created.status, 201) << created.body;
  const std::string path = created.location;
  EXPECT_EQ(path, "/v1/optimisations/" + std::to_string(created.doc()["id"].get<int>()));
  const json done = wait_for(path, [](const json& o) {
    return o["status"] != "queued" && o["status"] != "running";
  }, 120s);
  ASSERT_EQ(done["status"], "succeeded") << done.dump();
  // The default link: k = 3.76e7 N/m (scene.schema.json), f = 230 Hz; the issue's
  // tolerance is 0.1 kg.
  const double w_rad_s = 2 * 3.14159265358979323846 * 230;
  EXPECT_NEAR(done["best"]["design"]["link.mass_kg"].get<double>(), 3.76e7 / (w_rad_s * w_rad_s), 0.1);
  EXPECT_EQ(done["history"].size(), done["evaluations"].get<std::size_t>());
  EXPECT_LE(done["evaluations"].get<int>(), 40);
  const json list = get("/v1/optimisations?page_size=10").doc();
  ASSERT_EQ(list["optimisations"].size(), 1u);
  EXPECT_FALSE(list["optimisations"][0].contains("history")) << "a listing leaves the history out";
  expect_problem(post(path + "/cancel", std::string()), 409);
  const Answer again = post("/v1/optimisations", bare_optimisation("LN_SBPLX", 40));
  EXPECT_EQ(again.status, 200) << "the same description is the same optimisation";
  EXPECT_EQ(again.doc()["id"], created.doc()["id"]);
}

TEST_F(Api, CancellingAnOptimisationStopsIt) {
  // A DEM objective: each evaluation simulates 20 s, far longer than the test waits.
  json description = bare_optimisation("LN_COBYLA", 10);
  description["name"] = "long";
  description["scene"] = quick_scene();
  description["set"] = granudamp::testing::tiny_dem_set(20.0);
  description["variables"] = {{{"path", "granules.friction_granule"}, {"lower", 0.1}, {"upper", 0.6}}};
  description["objective"]["quantity"] = "damping_effect_dB";
  const Answer created = post("/v1/optimisations", description);
  ASSERT_EQ(created.status, 201) << created.body;
  wait_for("/v1/jobs?status=running", [](const json& p) { return p["jobs"].size() == 1; });
  const Answer cancelled = post(created.location + "/cancel", std::string());
  ASSERT_EQ(cancelled.status, 200) << cancelled.body;
  wait_for(created.location, [](const json& o) { return o["status"] == "cancelled"; }, 10s);
  wait_for("/v1/jobs?status=running", [](const json& p) { return p["jobs"].empty(); }, 10s);
}

TEST_F(Api, BadOptimisationsAreRefusedWithPointers) {
  const auto with = [](const std::function<void(json&)>& change) {
    json d = bare_optimisation("LN_SBPLX", 10);
    change(d);
    return d;
  };
  expect_problem(post("/v1/optimisations", with([](json& d) { d["variables"][0]["upper"] = 5; })),
                 422, "/variables/0/upper", "empty");
  expect_problem(post("/v1/optimisations", with([](json& d) { d["variables"][0]["lower"] = 60; })),
                 422, "/variables/0/lower");
  expect_problem(post("/v1/optimisations", with([](json& d) { d["variables"][0]["path"] = "link.mass"; })),
                 422, "/variables/0/path", "mass_kg");
  expect_problem(post("/v1/optimisations", with([](json& d) { d["algorithm"] = "LN_FOO"; })), 422,
                 "/algorithm", "LN_SBPLX");
  expect_problem(post("/v1/optimisations", with([](json& d) { d["max_evaluations"] = 0; })), 400,
                 "/max_evaluations");
  expect_problem(post("/v1/optimisations", with([](json& d) { d["scene"] = kQuick.string(); })), 422,
                 "/scene");
  expect_problem(post("/v1/optimisations", std::string("{")), 400);
  expect_problem(get("/v1/optimisations/999"), 404);
  EXPECT_EQ(get("/v1/optimisations").doc()["optimisations"].size(), 0u) << "nothing stored";
}

TEST_F(Api, SchemasAreServedByName) {
  const json list = get("/v1/schemas").doc();
  std::set<std::string> names;
  for (const json& s : list["schemas"]) names.insert(s["name"]);
  EXPECT_TRUE(names.count("scene") && names.count("sweep")) << list.dump();
  const Answer scene = get("/v1/schemas/scene");
  ASSERT_EQ(scene.status, 200);
  std::ifstream file(fs::path(GRANUDAMP_SOURCE_DIR) / "schemas" / "scene.schema.json");
  EXPECT_EQ(scene.doc(), json::parse(file)) << "the file in schemas/, unchanged";
  EXPECT_EQ(get("/v1/schemas/sweep.schema.json").status, 200);
}

// Every operation of the OpenAPI description is served, every route served is in it, and
// what each operation answers for a plain request is a status it documents.
TEST_F(Api, TheOpenApiDescriptionMatchesTheRoutesServed) {
  const Answer a = get("/v1/openapi.json");
  ASSERT_EQ(a.status, 200);
  const json doc = a.doc();
  EXPECT_EQ(doc["openapi"].get<std::string>().rfind("3.1", 0), 0u);
  std::set<std::pair<std::string, std::string>> described, served;
  for (const auto& [path, operations] : doc["paths"].items()) {
    for (const auto& [method, operation] : operations.items()) {
      std::string upper = method;
      std::transform(upper.begin(), upper.end(), upper.begin(), ::toupper);
      described.insert({upper, path});
      std::string concrete = path;
      for (const char* name : {"{id}", "{name}"}) {
        if (const std::size_t at = concrete.find(name); at != std::string::npos) {
          concrete.replace(at, std::string(name).size(), name == std::string("{id}") ? "1" : "scene");
        }
      }
      const Answer answer = upper == "GET" ? get(concrete) : post(concrete, std::string("{}"));
      EXPECT_TRUE(operation["responses"].contains(std::to_string(answer.status)))
          << upper << " " << concrete << " answered " << answer.status
          << ", which the description does not list";
    }
  }
  for (const granudamp::server::Route& r : granudamp::server::routes()) served.insert({r.method, r.path});
  EXPECT_EQ(described, served);
}

TEST(ApiAuth, ATokenGuardsEverythingButHealth) {
  const fs::path dir = fs::temp_directory_path() / ("granudamp_api_auth_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  {
    Server server(dir, (dir / "a.sqlite").string(), {"--token", "s3cret"});
    ASSERT_GT(server.port(), 0) << server.errors();
    auto http = server.client();
    EXPECT_EQ(answer_of(http->Get("/v1/health")).status, 200);
    const Answer none = answer_of(http->Get("/v1/sweeps"));
    EXPECT_EQ(none.status, 401);
    EXPECT_EQ(none.content_type, "application/problem+json");
    EXPECT_EQ(answer_of(http->Get("/v1/sweeps", {{"Authorization", "Bearer wrong"}})).status, 401);
    EXPECT_EQ(answer_of(http->Get("/v1/nowhere")).status, 401) << "reveals no route";
    EXPECT_EQ(answer_of(http->Post("/v1/runs", bare_scene(100).dump(), "application/json")).status,
              401);
    EXPECT_EQ(answer_of(http->Get("/v1/sweeps", {{"Authorization", "Bearer s3cret"}})).status, 200);
    EXPECT_EQ(granudamp::results::Store((dir / "a.sqlite").string()).queue().counts(0).total(), 0);
    server.process().signal(SIGTERM);
    EXPECT_EQ(server.process().wait(20s), 0);
  }
  {
    Process refused({"serve", "--db", (dir / "b.sqlite").string(), "--host", "0.0.0.0", "--port", "0"},
                    dir / "out", dir / "err");
    EXPECT_EQ(refused.wait(20s), 2) << "no token off loopback";
    std::ifstream err(dir / "err");
    std::ostringstream text;
    text << err.rdbuf();
    EXPECT_NE(text.str().find("--token"), std::string::npos) << text.str();
  }
  fs::remove_all(dir);
}

TEST_F(Api, SigtermPutsRunningJobsBackAndARestartFinishesThem) {
  // Jobs of a few seconds, so that one is caught running.
  const json sweep = post("/v1/sweeps", dem_sweep("term", 3.0, {0.5, 1.0})).doc();
  const std::string path = "/v1/sweeps/" + std::to_string(sweep["id"].get<int>());
  wait_for(path, [](const json& s) { return s["counts"]["running"] == 1; });
  server_->process().signal(SIGTERM);
  EXPECT_EQ(server_->process().wait(20s), 0) << server_->errors();
  {
    granudamp::results::Store store(db_);
    const granudamp::results::SweepCounts c = store.queue().counts(sweep["id"]);
    EXPECT_EQ(c.running, 0) << "released, not left running";
    EXPECT_EQ(c.queued + c.succeeded, 2);
    EXPECT_GE(c.queued, 1);
  }
  server_ = std::make_unique<Server>(dir_, db_);
  http_ = server_->client();
  // A guard against a stall, not a speed figure: the two 3 s DEM jobs at the automatic
  // step take a few seconds each on a quiet core.
  const json done = wait_until_finished(sweep["id"], 300s);
  EXPECT_EQ(done["counts"]["succeeded"], 2) << done.dump();
}

TEST_F(Api, AfterSigkillARestartCompletesTheSweepWithEveryPointOnce) {
  const std::vector<double> accelerations = {0.5, 0.75, 1.0, 1.5};
  // Jobs of a few seconds, so that one is caught running after another has finished.
  const json sweep = post("/v1/sweeps", dem_sweep("killed", 3.0, accelerations)).doc();
  const std::string path = "/v1/sweeps/" + std::to_string(sweep["id"].get<int>());
  wait_for(path, [](const json& s) {
    return s["counts"]["succeeded"].get<int>() >= 1 && s["counts"]["running"] == 1;
  }, 120s);
  server_->process().signal(SIGKILL);
  EXPECT_EQ(server_->process().wait(20s), 128 + SIGKILL);
  std::vector<double> finished_before;
  {
    granudamp::results::Store store(db_);
    for (const auto& job : store.queue().jobs(sweep["id"])) {
      if (job.status == granudamp::results::JobStatus::succeeded) finished_before.push_back(job.finished_unix_s);
    }
  }
  server_ = std::make_unique<Server>(dir_, db_);
  http_ = server_->client();
  // A guard against a stall, not a speed figure: the four 3 s DEM jobs take a few seconds
  // each on a quiet core.
  const json done = wait_until_finished(sweep["id"], 300s);
  EXPECT_EQ(done["counts"]["succeeded"], 4) << done.dump();
  const json table = get("/v1/results?sweep=" + std::to_string(sweep["id"].get<int>())).doc();
  std::multiset<double> seen;
  for (const json& row : table["rows"]) seen.insert(row["excitation_acceleration_m_s2"].get<double>());
  EXPECT_EQ(seen, std::multiset<double>(accelerations.begin(), accelerations.end()));
  granudamp::results::Store store(db_);
  int untouched = 0;
  for (const auto& job : store.queue().jobs(sweep["id"])) {
    untouched += std::count(finished_before.begin(), finished_before.end(), job.finished_unix_s) > 0;
  }
  EXPECT_EQ(untouched, static_cast<int>(finished_before.size())) << "finished jobs were not rerun";
}

// 32 clients for GRANUDAMP_API_LOAD_S seconds (10 by default) mix submissions of new runs
// with reads while two workers run them. No answer may be a 5xx or missing, and every
// submitted run must be in the store exactly once and succeed. Prints the throughput and
// latency it saw (figures, not assertions: the machine is shared).
TEST(ApiLoad, ThirtyTwoClientsLoseAndDuplicateNoJob) {
  const fs::path dir = fs::temp_directory_path() / ("granudamp_api_load_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string db = (dir / "load.sqlite").string();
  Server server(dir, db, {}, 2);
  ASSERT_GT(server.port(), 0) << server.errors();
  const char* env = std::getenv("GRANUDAMP_API_LOAD_S");
  const double seconds = env != nullptr ? std::atof(env) : 10.0;
  constexpr int kClients = 32;

  std::mutex mutex;
  const char* const kinds[] = {"POST /v1/runs", "GET /v1/jobs/{id}", "GET /v1/sweeps",
                               "GET /v1/jobs?status=queued"};
  std::vector<double> latencies_ms[4];
  std::vector<int> submitted;  // job ids the POSTs answered with
  std::atomic<int> failures{0}, server_errors{0};
  std::vector<std::thread> clients;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  for (int c = 0; c < kClients; ++c) {
    clients.emplace_back([&, c] {
      auto http = server.client();
      http->set_keep_alive(true);
      std::mt19937 random(static_cast<unsigned>(c));
      std::vector<double> mine[4];
      std::vector<int> my_jobs;
      for (int n = 0; Clock::now() < end; ++n) {
        const auto start = Clock::now();
        int kind = static_cast<int>(random() % 4);
        if (kind == 1 && my_jobs.empty()) kind = 0;
        const httplib::Result r = [&] {
          if (kind == 0) {
            // A scene no other request sends: a new job.
            httplib::Result posted = http->Post(
                "/v1/runs", bare_scene(80 + c + n * 1e-4).dump(), "application/json");
            if (posted && posted->status == 201) my_jobs.push_back(json::parse(posted->body)["id"]);
            return posted;
          }
          if (kind == 1) {
            return http->Get(("/v1/jobs/" + std::to_string(my_jobs[random() % my_jobs.size()])).c_str());
          }
          if (kind == 2) return http->Get("/v1/sweeps?page_size=20");
          return http->Get("/v1/jobs?status=queued&page_size=20");
        }();
        mine[kind].push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
        if (!r) {
          if (failures++ < 5) {
            std::fprintf(stderr, "no answer to %s after %.0f ms: %s\n", kinds[kind],
                         mine[kind].back(), httplib::to_string(r.error()).c_str());
          }
        } else if (r->status >= 500) {
          ++server_errors;
        }
      }
      const std::lock_guard lock(mutex);
      for (int k = 0; k < 4; ++k) {
        latencies_ms[k].insert(latencies_ms[k].end(), mine[k].begin(), mine[k].end());
      }
      submitted.insert(submitted.end(), my_jobs.begin(), my_jobs.end());
    });
  }
  for (std::thread& t : clients) t.join();
  EXPECT_EQ(failures.load(), 0) << "requests without an answer";
  EXPECT_EQ(server_errors.load(), 0) << "5xx answers; " << server.errors();
  std::vector<double> all;
  const auto quantile = [](std::vector<double>& v, double q) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
  };
  for (int k = 0; k < 4; ++k) {
    all.insert(all.end(), latencies_ms[k].begin(), latencies_ms[k].end());
    std::printf("api load: %-28s %6zu requests, p50 %7.2f ms, p99 %7.2f ms\n", kinds[k],
                latencies_ms[k].size(), quantile(latencies_ms[k], 0.5),
                quantile(latencies_ms[k], 0.99));
  }
  ASSERT_FALSE(all.empty());
  std::printf("api load: %d clients, %.0f s: %zu requests, %.0f requests/s, p50 %.2f ms, p99 "
              "%.2f ms, %zu runs submitted\n",
              kClients, seconds, all.size(), static_cast<double>(all.size()) / seconds,
              quantile(all, 0.5), quantile(all, 0.99), submitted.size());

  std::set<int> unique(submitted.begin(), submitted.end());
  EXPECT_EQ(unique.size(), submitted.size()) << "two submissions answered with one job";
  const auto deadline = Clock::now() + 120s;
  granudamp::results::Store store(db);
  while (Clock::now() < deadline &&
         store.queue().counts(0).succeeded < static_cast<int>(submitted.size())) {
    std::this_thread::sleep_for(100ms);
  }
  const granudamp::results::SweepCounts c = store.queue().counts(0);
  EXPECT_EQ(c.total(), static_cast<int>(submitted.size())) << "no job lost or added";
  EXPECT_EQ(c.succeeded, c.total());
  std::set<std::string> identities;
  for (const auto& job : store.queue().jobs(0)) {
    EXPECT_TRUE(unique.count(static_cast<int>(job.job_id))) << "a job nobody was told of";
    identities.insert(job.identity);
  }
  EXPECT_EQ(identities.size(), submitted.size()) << "each scene queued once";
  server.process().signal(SIGTERM);
  EXPECT_EQ(server.process().wait(30s), 0);
  fs::remove_all(dir);
}

}  // namespace
