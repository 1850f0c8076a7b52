// `granudamp serve` over TLS and its token settings (docs/reliability.md "TLS and tokens"): a
// real server with a certificate the test makes (openssl CLI, self-signed for
// 127.0.0.1), a real HTTPS client that verifies it, the token read from a file so that it
// is not in the process's command line, and the refusals of settings that would expose
// the server: a short token off loopback, a certificate or key that cannot be used.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>

#include "process.hpp"
#include "serve_process.hpp"
#include "temp_dir_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using granudamp::testing::Process;
using namespace std::chrono_literals;

const std::string kToken = "tls-test-token-0123456789abcdef";

std::string file_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class ServeTls : public granudamp::testing::TempDirTest {
 protected:
  ServeTls() : TempDirTest("granudamp_tls_", "store.sqlite") {}
  void SetUp() override {
    TempDirTest::SetUp();
    cert_ = dir_ / "cert.pem";
    key_ = dir_ / "key.pem";
    const std::string make_certificate =
        "openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 2 "
        "-subj /CN=127.0.0.1 -addext subjectAltName=IP:127.0.0.1 -keyout " +
        key_.string() + " -out " + cert_.string() + " 2>" + (dir_ / "openssl.err").string();
    ASSERT_EQ(std::system(make_certificate.c_str()), 0) << file_text(dir_ / "openssl.err");
    token_file_ = dir_ / "token";
    std::ofstream(token_file_) << kToken << "\n";
  }
  // The exit code of a serve that is expected to refuse its settings, and its stderr.
  int refused(const std::vector<std::string>& args) {
    std::vector<std::string> all = {"serve", "--db", db_, "--port", "0"};
    all.insert(all.end(), args.begin(), args.end());
    Process p(all, dir_ / "out.txt", dir_ / "err.txt");
    return p.wait(20s);
  }
  std::string errors() const { return file_text(dir_ / "err.txt"); }
  std::unique_ptr<httplib::SSLClient> https(int port) const {
    auto c = std::make_unique<httplib::SSLClient>("127.0.0.1", port);
    c->set_ca_cert_path(cert_.c_str());
    c->enable_server_certificate_verification(true);
    c->set_connection_timeout(5, 0);
    c->set_read_timeout(30, 0);
    return c;
  }
  fs::path cert_, key_, token_file_;
};

TEST_F(ServeTls, AnHttpsClientThatVerifiesTheCertificateIsServed) {
  granudamp::testing::Server server(dir_, db_,
                                    {"--tls-cert", cert_.string(), "--tls-key", key_.string(),
                                     "--token-file", token_file_.string()});
  ASSERT_GT(server.port(), 0) << server.errors();
  const auto client = https(server.port());
  const httplib::Headers auth = {{"Authorization", "Bearer " + kToken}};
  const auto health = client->Get("/v1/health");
  ASSERT_TRUE(health) << httplib::to_string(health.error());
  EXPECT_EQ(health->status, 200);
  EXPECT_EQ(client->Get("/v1/sweeps")->status, 401) << "the token holds over TLS";
  EXPECT_EQ(client->Get("/v1/sweeps", auth)->status, 200);
  // A body read through TLS, a job run, its result read back.
  const std::string scene =
      R"({"kind": "damper", "excitation": {"acceleration_m_s2": 1.0, "frequency_Hz": 230},)"
      R"( "granules": {"count": 0, "restitution": 0.04}})";
  const auto run = client->Post("/v1/runs", auth, scene, "application/json");
  ASSERT_TRUE(run);
  ASSERT_EQ(run->status, 201) << run->body;
  std::string status;
  for (int i = 0; i < 200 && status != "succeeded"; ++i) {
    const auto job = client->Get(run->get_header_value("Location"), auth);
    status = job ? nlohmann::json::parse(job->body).value("status", "") : "";
    if (status != "succeeded") std::this_thread::sleep_for(50ms);
  }
  EXPECT_EQ(status, "succeeded");

  // A client that does not trust the certificate is refused by its own check.
  httplib::SSLClient untrusting("127.0.0.1", server.port());
  untrusting.enable_server_certificate_verification(true);
  untrusting.set_ca_cert_path((dir_ / "no-such-ca.pem").c_str());
  EXPECT_FALSE(untrusting.Get("/v1/health"));
  // Plain HTTP to the TLS port gets no HTTP answer, and the server goes on.
  EXPECT_EQ(granudamp::testing::status_of(granudamp::testing::raw_exchange(
                server.port(), "GET /v1/health HTTP/1.1\r\nHost: x\r\n\r\n")),
            0);
  EXPECT_EQ(client->Get("/v1/health")->status, 200);

  // The token is nowhere in the command line (what ps shows to every user).
  const std::string cmdline =
      file_text("/proc/" + std::to_string(server.process().pid()) + "/cmdline");
  EXPECT_NE(cmdline.find("--token-file"), std::string::npos);
  EXPECT_EQ(cmdline.find(kToken), std::string::npos);
  server.process().signal(SIGTERM);
  EXPECT_EQ(server.process().wait(20s), 0) << server.errors();
}

// A client that connects and never starts its handshake holds a thread for the request
// timeout at most, as a slow plain-HTTP client does.
TEST_F(ServeTls, AHandshakeThatNeverComesIsDroppedAtTheRequestTimeout) {
  granudamp::testing::Server server(
      dir_, db_,
      {"--tls-cert", cert_.string(), "--tls-key", key_.string(), "--request-timeout", "2"});
  ASSERT_GT(server.port(), 0) << server.errors();
  const int silent = granudamp::testing::connect_to(server.port(), 20);
  ASSERT_GE(silent, 0);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(granudamp::testing::read_all(silent), "") << "closed without an answer";
  const double waited_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ::close(silent);
  std::printf("[ figures ] silent TLS client dropped after %.2f s (request timeout 2 s)\n",
              waited_s);
  EXPECT_LT(waited_s, 10.0) << "bound: the 2 s request timeout plus scheduling slack";
  EXPECT_EQ(https(server.port())->Get("/v1/health")->status, 200);
  server.process().signal(SIGTERM);
  EXPECT_EQ(server.process().wait(20s), 0) << server.errors();
}

TEST_F(ServeTls, SettingsThatWouldExposeTheServerAreRefused) {
  EXPECT_EQ(refused({"--host", "0.0.0.0", "--token", "short-token"}), 2);
  EXPECT_NE(errors().find("at least 16 characters"), std::string::npos) << errors();
  EXPECT_EQ(refused({"--tls-cert", cert_.string()}), 2);
  EXPECT_NE(errors().find("--tls-key"), std::string::npos) << errors();
  EXPECT_EQ(refused({"--tls-cert", token_file_.string(), "--tls-key", key_.string()}), 2);
  EXPECT_NE(errors().find("--tls-cert " + token_file_.string()), std::string::npos) << errors();
  EXPECT_EQ(refused({"--tls-cert", cert_.string(), "--tls-key", cert_.string()}), 2);
  EXPECT_NE(errors().find("--tls-key"), std::string::npos) << errors();
  std::ofstream(dir_ / "empty-token").close();
  EXPECT_EQ(refused({"--token-file", (dir_ / "empty-token").string()}), 2);
  EXPECT_NE(errors().find("--token-file"), std::string::npos) << errors();
  EXPECT_EQ(refused({"--token-file", (dir_ / "missing").string()}), 2);
  EXPECT_NE(errors().find("cannot be read"), std::string::npos) << errors();
}

}  // namespace
