// The dashboard's files as granudamp serve gives them (server/dashboard.cpp): compiled
// into the binary byte for byte, each with its type and the headers that keep the page to
// its origin, without a token while /v1 needs one; and the health figures the dashboard
// shows. A real ApiServer on a loopback port, asked with cpp-httplib's client. What the
// pages do with them is tested in a browser (tests/browser/).
#include <gtest/gtest.h>
#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "description_fixtures.hpp"
#include "server/api_server.hpp"
#include "temp_dir_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using namespace std::chrono_literals;

const fs::path kDashboard = fs::path(GRANUDAMP_SOURCE_DIR) / "server" / "dashboard";

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

class Dashboard : public granudamp::testing::TempDirTest {
 protected:
  Dashboard() : TempDirTest("granudamp_dashboard_", "dashboard.sqlite") {}

  void start(const std::string& token = "", int workers = 1) {
    granudamp::server::ServeSettings settings;
    settings.db = db_;
    settings.port = 0;
    settings.workers = workers;
    settings.token = token;
    server_ = std::make_unique<granudamp::server::ApiServer>(settings);
    serving_ = std::thread([this] { server_->serve(stop_); });
    http_ = std::make_unique<httplib::Client>("127.0.0.1", server_->port());
    http_->set_read_timeout(30, 0);
  }
  void TearDown() override {
    stop_ = true;
    if (serving_.joinable()) serving_.join();
    server_.reset();
    TempDirTest::TearDown();
  }

  httplib::Result get(const std::string& path, const httplib::Headers& headers = {}) {
    return http_->Get(path, headers);
  }

  std::atomic<bool> stop_{false};
  std::unique_ptr<granudamp::server::ApiServer> server_;
  std::thread serving_;
  std::unique_ptr<httplib::Client> http_;
};

TEST_F(Dashboard, EveryFileIsServedByteForByteWithItsTypeAndAnOriginOnlyPolicy) {
  start();
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(kDashboard)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = fs::relative(entry.path(), kDashboard).generic_string();
    const httplib::Result r = get("/dashboard/" + name);
    ASSERT_TRUE(r) << name;
    EXPECT_EQ(r->status, 200) << name;
    EXPECT_EQ(r->body, read_file(entry.path())) << name << ": the binary holds another version";
    const std::string type = r->get_header_value("Content-Type");
    const std::string ext = entry.path().extension().string();
    const std::string expected = ext == ".html"  ? "text/html; charset=utf-8"
                                 : ext == ".js"  ? "text/javascript; charset=utf-8"
                                 : ext == ".css" ? "text/css; charset=utf-8"
                                                 : "text/plain; charset=utf-8";
    EXPECT_EQ(type, expected) << name;
    EXPECT_NE(r->get_header_value("Content-Security-Policy").find("default-src 'self'"),
              std::string::npos)
        << name;
    EXPECT_EQ(r->get_header_value("X-Content-Type-Options"), "nosniff") << name;
    ++files;
  }
  // index.html, style.css, the scripts and the charting library with its licence.
  EXPECT_GE(files, 10);
  const httplib::Result index = get("/dashboard/");
  ASSERT_TRUE(index);
  EXPECT_EQ(index->body, read_file(kDashboard / "index.html"));
}

TEST_F(Dashboard, TheRootRedirectsToTheDashboardAndAnUnknownFileIsAProblem404) {
  start();
  for (const std::string path : {"/", "/dashboard"}) {
    const httplib::Result r = get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 302) << path;
    EXPECT_EQ(r->get_header_value("Location"), "/dashboard/") << path;
  }
  for (const std::string path : {"/dashboard/nope.js", "/dashboard/js/", "/dashboard/../routes.cpp",
                                 "/dashboard/%2e%2e/routes.cpp"}) {
    const httplib::Result r = get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 404) << path;
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json") << path;
  }
}

TEST_F(Dashboard, ItsFilesNeedNoTokenWhileTheApiDoes) {
  start("a-token-for-the-test");
  for (const std::string path :
       {"/", "/dashboard/", "/dashboard/js/app.js", "/dashboard/style.css"}) {
    const httplib::Result r = get(path);
    ASSERT_TRUE(r) << path;
    EXPECT_LT(r->status, 400) << path;
  }
  const httplib::Result refused = get("/v1/sweeps");
  ASSERT_TRUE(refused);
  EXPECT_EQ(refused->status, 401);
  const httplib::Result allowed =
      get("/v1/sweeps", {{"Authorization", "Bearer a-token-for-the-test"}});
  ASSERT_TRUE(allowed);
  EXPECT_EQ(allowed->status, 200);
}

// cpp-httplib 0.11 compresses with brotli at quality 11 for a client that accepts "br", as
// every browser does: seconds for a job listing. The server answers such a client plainly.
TEST_F(Dashboard, ABrowserThatAcceptsBrotliGetsPlainAnswers) {
  start();
  const httplib::Headers browser = {{"Accept-Encoding", "gzip, deflate, br, zstd"}};
  for (const std::string path :
       {"/dashboard/vendor/uPlot.iife.min.js", "/v1/sweeps", "/v1/health"}) {
    const httplib::Result r = get(path, browser);
    ASSERT_TRUE(r) << path;
    EXPECT_EQ(r->status, 200) << path;
    EXPECT_FALSE(r->has_header("Content-Encoding"))
        << path << ": " << r->get_header_value("Content-Encoding");
  }
  EXPECT_EQ(get("/dashboard/vendor/uPlot.iife.min.js", browser)->body,
            read_file(kDashboard / "vendor" / "uPlot.iife.min.js"));
}

TEST_F(Dashboard, HealthCountsTheWorkersTheQueueAndTheStoreBytes) {
  start("", 1);
  // Three long DEM jobs on one worker: one runs, two wait.
  std::ifstream quick(fs::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes" / "quick.json");
  const json sweep = {{"name", "three-long"},
                      {"scene", json::parse(quick)},
                      {"set", granudamp::testing::tiny_dem_set(5.0)},
                      {"axes", {{{"path", "granules.count"}, {"values", {4, 5, 6}}}}}};
  const httplib::Result posted = http_->Post("/v1/sweeps", sweep.dump(), "application/json");
  ASSERT_TRUE(posted);
  ASSERT_EQ(posted->status, 201) << posted->body;
  json health;
  for (auto deadline = std::chrono::steady_clock::now() + 20s;
       std::chrono::steady_clock::now() < deadline; std::this_thread::sleep_for(20ms)) {
    health = json::parse(get("/v1/health")->body);
    if (health["jobs_running"] == 1) break;
  }
  EXPECT_EQ(health["workers"], 1);
  EXPECT_EQ(health["jobs_running"], 1);
  EXPECT_EQ(health["jobs_queued"], 2);
  // The database and its write-ahead log, as the file system sizes them (a write between
  // the two looks may grow the log: the answer lies between the sizes before and after).
  const auto size_on_disk = [&] {
    std::error_code e;
    const auto wal = fs::file_size(db_ + "-wal", e);
    return fs::file_size(db_) + (e ? 0 : wal);
  };
  const std::uintmax_t before = size_on_disk();
  const std::uintmax_t reported = json::parse(get("/v1/health")->body)["store_bytes"];
  const std::uintmax_t after = size_on_disk();
  EXPECT_GE(reported, before);
  EXPECT_LE(reported, after);
  ASSERT_TRUE(http_->Post("/v1/sweeps/1/cancel", "", "application/json"));
}

// GET /v1/sweeps/{id}/columns: the same jobs, parameters and figures as the results table
// (results_view), element i of each column the i-th job; the reference is /v1/results of
// the same sweep, so the two answers must agree exactly (both print the stored doubles).
TEST_F(Dashboard, SweepColumnsHoldTheResultsTableJobByJob) {
  start("", 2);
  const httplib::Result posted = http_->Post(
      "/v1/sweeps", granudamp::testing::zero_granule_sweep("columns", {80, 230, 315, 400}).dump(),
      "application/json");
  ASSERT_TRUE(posted);
  ASSERT_EQ(posted->status, 201) << posted->body;
  const std::string id = std::to_string(json::parse(posted->body)["id"].get<int>());
  for (auto deadline = std::chrono::steady_clock::now() + 20s;
       std::chrono::steady_clock::now() < deadline &&
       json::parse(get("/v1/sweeps/" + id)->body)["counts"]["succeeded"] != 4;
       std::this_thread::sleep_for(20ms)) {
  }
  const httplib::Result r =
      get("/v1/sweeps/" + id + "/columns?scalars=transmissibility_dB,damping_effect_dB");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->body.find('\n'), r->body.size() - 1) << "one line: no indentation";
  const json c = json::parse(r->body);
  const json table = json::parse(get("/v1/results?sweep=" + id)->body)["rows"];
  ASSERT_EQ(c["jobs"], 4);
  ASSERT_EQ(table.size(), 4u);
  // The swept axis first, then the scene's other reported numbers.
  ASSERT_GE(c["parameters"].size(), 2u);
  EXPECT_EQ(c["parameters"][0]["path"], "excitation.frequency_Hz");
  ASSERT_EQ(c["scalars"].size(), 2u);
  EXPECT_EQ(c["scalars"][0]["name"], "transmissibility_dB");
  EXPECT_EQ(c["scalars"][1]["name"], "damping_effect_dB");
  for (std::size_t i = 0; i < 4; ++i) {
    const json& row = table[i];
    EXPECT_EQ(c["columns"]["id"][i], row["job_id"]);
    EXPECT_EQ(c["columns"]["index"][i], i);
    EXPECT_EQ(c["columns"]["status"][i], "succeeded");
    EXPECT_EQ(c["columns"]["wall_time_s"][i], row["wall_time_s"]);
    for (const json& parameter : c["parameters"]) {  // each as results_view has it
      std::string column = parameter["path"];
      std::replace(column.begin(), column.end(), '.', '_');
      ASSERT_TRUE(row.contains(column)) << column;
      EXPECT_EQ(parameter["values"][i], row[column]) << column;
    }
    EXPECT_EQ(c["scalars"][0]["values"][i], row["transmissibility_dB"]);
    EXPECT_EQ(c["scalars"][1]["values"][i], row["damping_effect_dB"]);
  }
  const json names = c["scalar_names"];
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  EXPECT_NE(std::find(names.begin(), names.end(), "bare_transmissibility_dB"), names.end());

  // A name no result has is refused, naming the parameter and what is accepted.
  const httplib::Result typo = get("/v1/sweeps/" + id + "/columns?scalars=transmisibility_dB");
  ASSERT_TRUE(typo);
  EXPECT_EQ(typo->status, 400);
  const json problem = json::parse(typo->body);
  EXPECT_EQ(problem["errors"][0]["parameter"], "scalars");
  EXPECT_NE(problem["detail"].get<std::string>().find("transmissibility_dB"), std::string::npos);
  EXPECT_EQ(get("/v1/sweeps/" + id + "/columns?scalars=a,,b")->status, 400);
  EXPECT_EQ(get("/v1/sweeps/999/columns")->status, 404);
}

}  // namespace
