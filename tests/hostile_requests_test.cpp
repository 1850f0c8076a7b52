// A real token-less `granudamp serve` on loopback (the default) against requests a careless
// or hostile client sends, on raw sockets: bytes inside one request are never run as a
// second request, Range never cuts an answer, no file a client names is opened, a refused
// request queues nothing, a web page of another site or name is refused, parsing costs
// are bounded, and a client's mistake is a 4xx naming its field.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "description_fixtures.hpp"
#include "serve_process.hpp"
#include "temp_dir_fixture.hpp"

namespace {

using namespace std::chrono_literals;
using granudamp::testing::raw_exchange;
using granudamp::testing::status_of;
using nlohmann::json;

const std::string kHealth = "GET /v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";

json bare_scene() {
  return {{"kind", "damper"},
          {"excitation", {{"acceleration_m_s2", 1.0}, {"frequency_Hz", 230}}},
          {"granules", {{"count", 0}, {"restitution", 0.04}}}};
}

// How many answers (status lines) came back on one connection.
int answers_in(const std::string& reply) {
  int n = 0;
  for (std::size_t at = reply.find("HTTP/1.1 "); at != std::string::npos;
       at = reply.find("HTTP/1.1 ", at + 1)) {
    ++n;
  }
  return n;
}

std::string body_of(const std::string& reply) {
  const std::size_t head_end = reply.find("\r\n\r\n");
  return head_end == std::string::npos ? "" : reply.substr(head_end + 4);
}

class HostileRequests : public granudamp::testing::TempDirTest {
 protected:
  HostileRequests() : TempDirTest("granudamp_requests_", "requests.sqlite") {}
  void SetUp() override {
    TempDirTest::SetUp();
    server_ = std::make_unique<granudamp::testing::Server>(dir_, db_);
    ASSERT_GT(server_->port(), 0) << server_->errors();
    host_ = "127.0.0.1:" + std::to_string(server_->port());
  }
  void TearDown() override {
    if (server_) {
      server_->process().signal(SIGTERM);
      EXPECT_EQ(server_->process().wait(20s), 0) << server_->errors();
    }
    server_.reset();
    TempDirTest::TearDown();
  }
  std::string exchange(const std::string& request) {
    return raw_exchange(server_->port(), request);
  }
  // A POST of `body` as JSON on its own connection, with `headers` (each ending in CRLF).
  std::string post(const std::string& target, const std::string& body,
                   const std::string& headers = "") {
    return exchange("POST " + target + " HTTP/1.1\r\nHost: " + host_ +
                    "\r\nConnection: close\r\nContent-Type: application/json\r\n" + headers +
                    "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body);
  }
  json get_json(const std::string& path) {
    const std::string reply =
        exchange("GET " + path + " HTTP/1.1\r\nHost: " + host_ + "\r\nConnection: close\r\n\r\n");
    EXPECT_EQ(status_of(reply), 200) << reply.substr(0, 2000);
    return json::parse(body_of(reply));
  }
  std::size_t sweeps_stored() { return get_json("/v1/sweeps")["sweeps"].size(); }
  // The problem document of `reply`, checked to have `status`.
  static json problem_of(const std::string& reply, int status) {
    EXPECT_EQ(status_of(reply), status) << reply.substr(0, 2000);
    EXPECT_NE(reply.find("application/problem+json"), std::string::npos) << reply.substr(0, 500);
    return json::parse(body_of(reply), nullptr, false);
  }
  static bool names(const json& problem, const std::string& key, const std::string& value) {
    for (const json& e : problem.value("errors", json::array())) {
      if (e.value(key, "") == value) return true;
    }
    return false;
  }
  std::unique_ptr<granudamp::testing::Server> server_;
  std::string host_;
};

// Each request below hides a second request (a GET of /v1/health) where a parser that
// misreads its length would take it for the next one. cpp-httplib 0.11 alone answered
// each twice (or ran the hidden one); now each gets one refusal, says Connection: close,
// and the connection ends there (RFC 9112 6.3).
TEST_F(HostileRequests, AMessageWhoseLengthIsAmbiguousIsRefusedOnceAndItsConnectionClosed) {
  const std::string hidden = kHealth;
  const std::string length = std::to_string(hidden.size());
  struct Case {
    const char* what;
    std::string request;
    int status;
  };
  const std::vector<Case> cases = {
      {"two differing Content-Length",
       "POST /v1/runs HTTP/1.1\r\nHost: " + host_ +
           "\r\nContent-Type: application/json\r\nContent-Length: 0\r\nContent-Length: " + length +
           "\r\n\r\n" + hidden,
       400},
      {"a GET with a body",
       "GET /v1/health HTTP/1.1\r\nHost: " + host_ + "\r\nContent-Length: " + length + "\r\n\r\n" +
           hidden,
       400},
      {"Content-Length beside an unknown Transfer-Encoding",
       "POST /v1/runs HTTP/1.1\r\nHost: " + host_ +
           "\r\nContent-Type: application/json\r\nTransfer-Encoding: gzip\r\nContent-Length: " +
           length + "\r\n\r\n" + hidden,
       400},
      {"an unknown Transfer-Encoding",
       "POST /v1/runs HTTP/1.1\r\nHost: " + host_ +
           "\r\nContent-Type: application/json\r\nTransfer-Encoding: gzip, chunked\r\n\r\n" +
           hidden,
       501},
      {"a Content-Length that is not a number",
       "POST /v1/runs HTTP/1.1\r\nHost: " + host_ +
           "\r\nContent-Type: application/json\r\nContent-Length: 1%30\r\n\r\n" + hidden,
       400},
      {"a header line over 8 KiB",
       "GET /v1/health HTTP/1.1\r\nHost: " + host_ + "\r\nX-Long: " + std::string(9000, 'a') +
           "\r\n\r\n" + hidden,
       431},
      {"an unknown method with a body",
       "BREW /v1/health HTTP/1.1\r\nHost: " + host_ + "\r\nContent-Length: " + length + "\r\n\r\n" +
           hidden,
       501},
      {"a line ending in LF alone",
       "GET /v1/health HTTP/1.1\r\nHost: " + host_ + "\nContent-Length: " + length + "\r\n\r\n" +
           hidden,
       400},
      {"white space before a header's colon",
       "POST /v1/runs HTTP/1.1\r\nHost: " + host_ +
           "\r\nContent-Type: application/json\r\nContent-Length : " + length + "\r\n\r\n" + hidden,
       400},
      // Refused before its body is read (415: not JSON): the body must not be parsed.
      {"a body the server refuses unread",
       "POST /v1/runs HTTP/1.1\r\nHost: " + host_ +
           "\r\nContent-Type: text/plain\r\nContent-Length: " + length + "\r\n\r\n" + hidden,
       415},
  };
  for (const Case& c : cases) {
    const std::string reply = exchange(c.request);
    EXPECT_EQ(status_of(reply), c.status) << c.what << ":\n" << reply.substr(0, 1500);
    EXPECT_EQ(answers_in(reply), 1) << c.what << ": the hidden request was answered:\n"
                                    << reply.substr(0, 3000);
    EXPECT_NE(reply.find("Connection: close"), std::string::npos) << c.what << ":\n"
                                                                  << reply.substr(0, 1500);
  }
  EXPECT_EQ(sweeps_stored(), 0u) << "a refused request queued something";
}

// The checks above close only what they must: requests whose length is clear keep their
// connection, so that a keep-alive client is served as before.
TEST_F(HostileRequests, RequestsOfClearLengthStillShareTheirConnection) {
  const std::string body = bare_scene().dump();
  const std::string reply = exchange(
      "POST /v1/runs HTTP/1.1\r\nHost: " + host_ +
      "\r\nContent-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) +
      "\r\n\r\n" + body + kHealth + "GET /v1/health HTTP/1.1\r\nHost: " + host_ +
      "\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(answers_in(reply), 3) << reply.substr(0, 3000);
  EXPECT_EQ(status_of(reply), 201) << reply.substr(0, 1500);
  // A chunked body is read to its end, answered, and its connection closed (its end is not
  // tracked, so the next bytes are not trusted to be a request).
  const std::string chunked =
      exchange("POST /v1/runs HTTP/1.1\r\nHost: " + host_ +
               "\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n" +
               [&] {
                 char size[16];
                 std::snprintf(size, sizeof size, "%zx", body.size());
                 return std::string(size);
               }() +
               "\r\n" + body + "\r\n0\r\n\r\n" + kHealth);
  EXPECT_EQ(status_of(chunked), 200) << chunked.substr(0, 1500);  // the same run: found
  EXPECT_EQ(answers_in(chunked), 1) << chunked.substr(0, 3000);
  EXPECT_NE(chunked.find("Connection: close"), std::string::npos) << chunked.substr(0, 1500);
}

// 2,000 overlapping ranges of the 51 kB charting library once answered 68 MB; a Range on
// /v1/health answered 200 with a part. Ranges are served nowhere: the whole answer, 200.
TEST_F(HostileRequests, RangeIsIgnoredEverywhere) {
  const std::string file = "/dashboard/vendor/uPlot.iife.min.js";
  const std::string whole =
      exchange("GET " + file + " HTTP/1.1\r\nHost: " + host_ + "\r\nConnection: close\r\n\r\n");
  ASSERT_EQ(status_of(whole), 200);
  std::string ranges = "bytes=0-";
  for (int i = 1; i < 2000; ++i) ranges += ",0-";
  const std::string many = exchange("GET " + file + " HTTP/1.1\r\nHost: " + host_ +
                                    "\r\nRange: " + ranges + "\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(status_of(many), 200);
  EXPECT_EQ(body_of(many), body_of(whole)) << "answered " << many.size() << " bytes";
  EXPECT_EQ(many.find("multipart/byteranges"), std::string::npos);
  const std::string health = exchange("GET /v1/health HTTP/1.1\r\nHost: " + host_ +
                                      "\r\nRange: bytes=0-5\r\nConnection: close\r\n\r\n");
  EXPECT_EQ(status_of(health), 200);
  EXPECT_EQ(health.find("Content-Range"), std::string::npos) << health;
  EXPECT_TRUE(json::accept(body_of(health))) << "a part of the document: " << body_of(health);
}

// /dev/zero once made the server read until memory ran out, and a FIFO held a handler and
// shutdown. Both are refused on every route before anything opens them (a FIFO opened for
// reading would block this test's exchange until its timeout) and SIGTERM stays prompt.
TEST_F(HostileRequests, AFileAClientNamesIsRefusedBeforeItIsOpenedOnEveryRoute) {
  const std::string fifo = (dir_ / "fifo").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  for (const std::string& file : {std::string("/dev/zero"), fifo}) {
    json scene = bare_scene();
    scene["granules"] = {{"packing_file", file}, {"restitution", 0.04}};
    json run_problem = problem_of(post("/v1/runs", scene.dump()), 422);
    EXPECT_TRUE(names(run_problem, "pointer", "/granules/packing_file")) << run_problem.dump(2);

    json sweep = {{"name", "files"}, {"scene", scene}};
    for (const std::string target : {"/v1/sweeps", "/v1/sweeps?dry_run=true"}) {
      const json p = problem_of(post(target, sweep.dump()), 422);
      EXPECT_TRUE(names(p, "pointer", "/scene/granules/packing_file")) << target << p.dump(2);
    }
    sweep["scene"] = bare_scene();
    sweep["set"] = {{"granules.packing_file", file}};
    EXPECT_TRUE(names(problem_of(post("/v1/sweeps?dry_run=true", sweep.dump()), 422), "pointer",
                      "/set/granules.packing_file"));
    sweep.erase("set");
    sweep["axes"] = {{{"path", "granules.packing_file"}, {"values", {1}}}};
    EXPECT_TRUE(
        names(problem_of(post("/v1/sweeps", sweep.dump()), 422), "pointer", "/axes/0/path"));

    const json optimisation = {
        {"name", "files"},
        {"scene", scene},
        {"variables", {{{"path", "link.inner_diameter_m"}, {"lower", 0.01}, {"upper", 0.04}}}},
        {"objective", {{"quantity", "damping_effect_dB"}, {"goal", "maximise"}}},
        {"max_evaluations", 2}};
    EXPECT_TRUE(names(problem_of(post("/v1/optimisations", optimisation.dump()), 422), "pointer",
                      "/scene/granules/packing_file"));
  }
  EXPECT_EQ(sweeps_stored(), 0u);
}

// ?dry_run=1 and ?dry_run=yes once queued for real; a dry run stored under a key was
// replayed to the real request; an empty key was taken for none.
TEST_F(HostileRequests, DryRunsAndQueryParametersAreTakenOnlyAsDocumented) {
  const std::string sweep = granudamp::testing::zero_granule_sweep("dry", {100, 200}).dump();
  for (const std::string value : {"1", "yes", "TRUE", ""}) {
    const json p = problem_of(post("/v1/sweeps?dry_run=" + value, sweep), 400);
    EXPECT_TRUE(names(p, "parameter", "dry_run")) << value << ": " << p.dump(2);
  }
  const json unknown = problem_of(post("/v1/sweeps?dryrun=true", sweep), 400);
  EXPECT_TRUE(names(unknown, "parameter", "dryrun")) << unknown.dump(2);
  const json twice = problem_of(post("/v1/sweeps?dry_run=true&dry_run=false", sweep), 400);
  EXPECT_TRUE(names(twice, "parameter", "dry_run")) << twice.dump(2);
  const std::string on_get = exchange("GET /v1/jobs?colour=red HTTP/1.1\r\nHost: " + host_ +
                                      "\r\nConnection: close\r\n\r\n");
  EXPECT_TRUE(names(problem_of(on_get, 400), "parameter", "colour"));
  EXPECT_EQ(sweeps_stored(), 0u) << "a refused request queued something";

  // A dry run under a key, then the real request under it: the real one queues.
  const std::string dry = post("/v1/sweeps?dry_run=true", sweep, "Idempotency-Key: k1\r\n");
  EXPECT_EQ(status_of(dry), 200) << dry.substr(0, 1500);
  EXPECT_EQ(sweeps_stored(), 0u);
  const std::string real = post("/v1/sweeps", sweep, "Idempotency-Key: k1\r\n");
  EXPECT_EQ(status_of(real), 201) << real.substr(0, 1500);
  EXPECT_EQ(real.find("Idempotent-Replayed"), std::string::npos) << real.substr(0, 1500);
  EXPECT_EQ(sweeps_stored(), 1u);
  // And a dry run after it is a dry run again, not the stored 201.
  EXPECT_EQ(status_of(post("/v1/sweeps?dry_run=true", sweep, "Idempotency-Key: k1\r\n")), 200);

  const json empty = problem_of(post("/v1/sweeps", sweep, "Idempotency-Key:\r\n"), 400);
  EXPECT_NE(empty.value("detail", "").find("Idempotency-Key"), std::string::npos) << empty.dump();
  EXPECT_EQ(sweeps_stored(), 1u);
}

// Eight requests with one key and eight bodies, at once, once created eight sweeps (and
// answered one 201, seven 422): the key is now claimed before a request runs.
TEST_F(HostileRequests, ConcurrentRequestsWithOneKeyCreateExactlyOneSweep) {
  constexpr int kRequests = 8;
  std::vector<std::string> replies(kRequests);
  std::vector<std::thread> clients;
  for (int i = 0; i < kRequests; ++i) {
    clients.emplace_back([&, i] {
      const std::string body =
          granudamp::testing::zero_granule_sweep("race-" + std::to_string(i), {100.0 + i}).dump();
      replies[static_cast<std::size_t>(i)] = post("/v1/sweeps", body, "Idempotency-Key: race\r\n");
    });
  }
  for (std::thread& t : clients) t.join();
  int created = 0, refused = 0;
  for (const std::string& reply : replies) {
    if (status_of(reply) == 201) ++created;
    if (status_of(reply) == 422) ++refused;
  }
  EXPECT_EQ(created, 1);
  EXPECT_EQ(refused, kRequests - 1);
  EXPECT_EQ(sweeps_stored(), 1u);
}

// Without a token any page the user's browser opens may send requests to the port: a
// cross-site form post (text/plain, no preflight) once queued a job, and a foreign Host
// (DNS rebinding's first step) was served.
TEST_F(HostileRequests, PagesOfOtherSitesAndOtherNamesAreRefusedWithoutAToken) {
  const std::string scene = bare_scene().dump();
  const auto send = [&](const std::string& headers) {
    return exchange("POST /v1/runs HTTP/1.1\r\nConnection: close\r\n" + headers +
                    "Content-Length: " + std::to_string(scene.size()) + "\r\n\r\n" + scene);
  };
  EXPECT_EQ(status_of(send("Host: " + host_ +
                           "\r\nOrigin: http://evil.example\r\nContent-Type: text/plain\r\n")),
            403);
  EXPECT_EQ(
      status_of(send("Host: " + host_ +
                     "\r\nOrigin: http://evil.example\r\nContent-Type: application/json\r\n")),
      403);
  EXPECT_EQ(
      status_of(send("Host: " + host_ + "\r\nOrigin: null\r\nContent-Type: application/json\r\n")),
      403);
  EXPECT_EQ(status_of(send("Host: " + host_ + "\r\nContent-Type: text/plain\r\n")), 415);
  EXPECT_EQ(
      status_of(send("Host: " + host_ + "\r\nContent-Type: application/x-www-form-urlencoded\r\n")),
      415);
  EXPECT_EQ(status_of(send("Host: evil.example\r\nContent-Type: application/json\r\n")), 403);
  EXPECT_EQ(status_of(exchange("GET /v1/health HTTP/1.1\r\nHost: evil.example:" +
                               std::to_string(server_->port()) + "\r\nConnection: close\r\n\r\n")),
            403);
  EXPECT_EQ(status_of(exchange("GET /dashboard/ HTTP/1.1\r\nHost: evil.example\r\n"
                               "Connection: close\r\n\r\n")),
            403);
  EXPECT_EQ(sweeps_stored(), 0u) << "a refused request queued a job";
  // The server's own page (its Origin) and a client without one are served.
  EXPECT_EQ(status_of(send("Host: " + host_ + "\r\nOrigin: http://" + host_ +
                           "\r\nContent-Type: application/json; charset=utf-8\r\n")),
            201);
  EXPECT_EQ(status_of(send("Host: localhost:" + std::to_string(server_->port()) +
                           "\r\nContent-Type: application/json\r\n")),
            200);  // the same run, found
}

// 100,000 unknown keys once answered 32 MB, one error each; a set path of 32,000 parts
// took 3 s (quadratic). Now the answer lists at most 100 errors and 16 KiB of detail, and a
// path of 300,000 parts is refused at once (quadratic work would run past this test's
// 10 s socket timeout, answering nothing).
TEST_F(HostileRequests, ParsingCostsAreBounded) {
  json scene = bare_scene();
  for (int i = 0; i < 100000; ++i) {
    std::string key = "k";  // not "k" + ...: GCC 12 warns of a false overlap (-Wrestrict)
    key += std::to_string(i);
    scene[key] = 0;
  }
  const std::string many = post("/v1/runs", scene.dump());
  const json p = problem_of(many, 400);
  EXPECT_LE(p["errors"].size(), 101u);
  EXPECT_LT(many.size(), 128u << 10) << "answered " << many.size() << " bytes";
  std::printf("[ figures ] 100,000 unknown keys (%zu bytes): answered %zu bytes\n",
              scene.dump().size(), many.size());

  std::string path = "a";
  for (int i = 1; i < 300000; ++i) path += ".a";
  json sweep = granudamp::testing::zero_granule_sweep("deep", {100});
  sweep["set"] = {{path, 1}};
  const auto start = std::chrono::steady_clock::now();
  const std::string deep = post("/v1/sweeps?dry_run=true", sweep.dump());
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_GE(status_of(deep), 400) << deep.substr(0, 500);
  EXPECT_LT(status_of(deep), 500) << deep.substr(0, 500);
  EXPECT_LT(deep.size(), 128u << 10);
  std::printf("[ figures ] a set path of 300,000 parts: answered %d in %.3f s\n", status_of(deep),
              seconds);
}

// A value, a path or a key of a megabyte in a body: its refusal names its field and echoes
// only its first characters and its size (engine/error.hpp echoed). Before, a set value of
// 1 MB answered 49 kB, a path or a key of 1 MB 33-82 kB (each text cut at 16 KiB only).
TEST_F(HostileRequests, ARefusalEchoesAtMostTheFirstCharactersOfAHugeValue) {
  const std::string big(1 << 20, 'x');
  const std::string digits(1 << 20, '7');
  json count_string = bare_scene();
  count_string["granules"]["count"] = big;
  std::string count_literal = bare_scene().dump();  // a number literal of 1 MB
  count_literal.replace(count_literal.find("\"count\":0"), 9, "\"count\":" + digits);
  json unknown_key = bare_scene();
  unknown_key[big] = 1;
  json set_value = granudamp::testing::zero_granule_sweep("huge", {100});
  set_value["set"] = {{"granules.count", big}};
  json set_path = granudamp::testing::zero_granule_sweep("huge", {100});
  set_path["set"] = {{big, 1}};
  json axis_path = granudamp::testing::zero_granule_sweep("huge", {100});
  axis_path["axes"][0]["path"] = big;
  struct Case {
    const char* what;
    std::string target, body;
    int status;
    std::string pointer;  // an error names it
  };
  const std::vector<Case> cases = {
      {"a string of 1 MB as the granule count", "/v1/runs", count_string.dump(), 400,
       "/granules/count"},
      {"a number literal of 1 MB as the granule count", "/v1/runs", count_literal, 400,
       "/granules/count"},
      {"a key of 1 MB", "/v1/runs", unknown_key.dump(), 400, ""},
      {"a set value of 1 MB", "/v1/sweeps?dry_run=true", set_value.dump(), 422,
       "/set/granules.count"},
      {"a set path of 1 MB", "/v1/sweeps?dry_run=true", set_path.dump(), 422, ""},
      {"an axis path of 1 MB", "/v1/sweeps?dry_run=true", axis_path.dump(), 422, "/axes/0/path"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    const std::string reply = post(c.target, c.body);
    const json p = problem_of(reply, c.status);
    EXPECT_LT(reply.size(), 4096u) << reply.substr(0, 4096);
    if (!c.pointer.empty()) {
      EXPECT_TRUE(names(p, "pointer", c.pointer)) << p.dump(2);
    } else {
      // The pointer is the key itself: cut as a message echoes it, its size said.
      ASSERT_TRUE(p.contains("errors")) << p.dump(2);
      const std::string pointer = p["errors"][0].value("pointer", "");
      EXPECT_NE(pointer.find("xxxxxxxx... (10485"), std::string::npos) << pointer;
    }
    std::printf("[ figures ] %s: answered %d with %zu bytes\n", c.what, status_of(reply),
                reply.size());
  }
  EXPECT_EQ(sweeps_stored(), 0u);
}

// The same axis path twice was a 500 (SQLite's UNIQUE constraint) over HTTP.
TEST_F(HostileRequests, TheSameAxisTwiceIsTheClientsMistakeNamed) {
  json sweep = granudamp::testing::zero_granule_sweep("twice", {100, 200});
  sweep["axes"].push_back({{"path", "excitation.frequency_Hz"}, {"values", {100, 300}}});
  const json p = problem_of(post("/v1/sweeps", sweep.dump()), 422);
  EXPECT_TRUE(names(p, "pointer", "/axes/0/path")) << p.dump(2);
  EXPECT_EQ(p.dump().find("UNIQUE"), std::string::npos) << p.dump(2);
  EXPECT_EQ(sweeps_stored(), 0u);
}

}  // namespace
