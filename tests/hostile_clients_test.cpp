// A real `granudamp serve` against clients that connect and send nothing, send a byte at a
// time, send endless headers or an endless chunked body: an authorised request still
// gets its answer, each limit answers its own status, and SIGTERM ends the server
// promptly with those clients still connected.
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/resource.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <string>
#include <thread>
#include <vector>

#include "serve_process.hpp"
#include "temp_dir_fixture.hpp"

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using granudamp::testing::connect_to;
using granudamp::testing::raw_exchange;
using granudamp::testing::read_all;
using granudamp::testing::status_of;

const std::string kToken = "a-token-of-thirty-two-characters";

bool send_text(int sock, const std::string& text) {
  for (std::size_t sent = 0; sent < text.size();) {
    const ssize_t n = ::send(sock, text.data() + sent, text.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return false;
    sent += static_cast<std::size_t>(n);
  }
  return true;
}

// Connections that stay open until the object goes: `idle` send nothing, `slow` send a
// request head one byte every 200 ms (a "slowloris").
class HostileCrowd {
 public:
  HostileCrowd(int port, int idle, int slow) {
    for (int i = 0; i < idle + slow; ++i) {
      const int sock = connect_to(port, 1);
      if (sock < 0) continue;
      (i < idle ? idle_ : slow_).push_back(sock);
    }
    dripper_ = std::thread([this] {
      const std::string head = "GET /v1/health HTTP/1.1\r\nHost: x\r\nX-Slow: ";
      for (std::size_t k = 0; !stop_; ++k) {
        for (const int sock : slow_) {
          const char byte = k < head.size() ? head[k] : 'a';
          ::send(sock, &byte, 1, MSG_NOSIGNAL | MSG_DONTWAIT);
        }
        std::this_thread::sleep_for(200ms);
      }
    });
  }
  ~HostileCrowd() {
    stop_ = true;
    dripper_.join();
    for (const int sock : idle_) ::close(sock);
    for (const int sock : slow_) ::close(sock);
  }
  std::size_t opened() const { return idle_.size() + slow_.size(); }
  const std::vector<int>& idle() const { return idle_; }

 private:
  std::vector<int> idle_, slow_;
  std::atomic<bool> stop_{false};
  std::thread dripper_;
};

class HostileClients : public granudamp::testing::TempDirTest {
 protected:
  HostileClients() : TempDirTest("granudamp_clients_", "clients.sqlite") {}
  void start(std::vector<std::string> extra = {}) {
    // Both ends of 600 connections live in this test's process and the server's.
    rlimit files{};
    getrlimit(RLIMIT_NOFILE, &files);
    files.rlim_cur = std::max<rlim_t>(files.rlim_cur, std::min<rlim_t>(files.rlim_max, 4096));
    setrlimit(RLIMIT_NOFILE, &files);
    extra.insert(extra.end(), {"--token", kToken});
    server_ = std::make_unique<granudamp::testing::Server>(dir_, db_, extra);
    ASSERT_GT(server_->port(), 0) << server_->errors();
  }
  void TearDown() override {
    if (server_) {
      server_->process().signal(SIGTERM);
      server_->process().wait(20s);
    }
    server_.reset();
    TempDirTest::TearDown();
  }
  // An authorised GET /v1/health: its status (0: no answer) and how long it took.
  std::pair<int, double> timed_health() {
    const auto start = Clock::now();
    auto client = server_->client();
    client->set_read_timeout(60, 0);
    client->set_connection_timeout(60, 0);
    const httplib::Result r = client->Get("/v1/health", {{"Authorization", "Bearer " + kToken}});
    return {r ? r->status : 0, std::chrono::duration<double>(Clock::now() - start).count()};
  }
  std::unique_ptr<granudamp::testing::Server> server_;
};

// 300 idle and 300 slow connections once made /v1/health wait 14.5 s or forever (64 HTTP
// threads each held by one). Now a connection without a complete head gives its thread
// up after 1 s while others wait: 600 / 64 threads is ~10 such rounds. The bound, 30 s,
// is 3 times that and 8 times below the old "never".
TEST_F(HostileClients, SlowAndIdleConnectionsDoNotStallAnAuthorisedRequestAndSigtermIsPrompt) {
  start();
  HostileCrowd crowd(server_->port(), 300, 300);
  ASSERT_GE(crowd.opened(), 550u);
  std::this_thread::sleep_for(500ms);  // the crowd holds every thread now
  const auto [status, seconds] = timed_health();
  EXPECT_EQ(status, 200);
  EXPECT_LT(seconds, 30.0) << "GET /v1/health took " << seconds << " s";
  std::printf("[ figures ] /v1/health among 300 idle + 300 slow connections: %.2f s\n", seconds);
  // SIGTERM with the crowd still connected: the reads notice stop() within 50 ms; the
  // bound, 5 s, leaves room for a loaded machine.
  const auto before = Clock::now();
  server_->process().signal(SIGTERM);
  const int exit_code = server_->process().wait(20s);
  const double stop_s = std::chrono::duration<double>(Clock::now() - before).count();
  EXPECT_EQ(exit_code, 0) << server_->errors();
  EXPECT_LT(stop_s, 5.0) << "SIGTERM took " << stop_s << " s";
  std::printf("[ figures ] SIGTERM to exit among 600 hostile connections: %.2f s\n", stop_s);
  server_.reset();
}

TEST_F(HostileClients, ConnectionsOverTheCapAreAnswered503AtOnce) {
  start({"--max-connections", "8", "--http-threads", "4"});
  HostileCrowd crowd(server_->port(), 40, 0);
  std::this_thread::sleep_for(1s);  // accepted, and answered where over the cap
  int refused = 0;
  for (const int sock : crowd.idle()) {
    pollfd p{sock, POLLIN, 0};
    if (::poll(&p, 1, 0) > 0) {
      char head[16] = {};
      if (::recv(sock, head, sizeof head - 1, MSG_DONTWAIT) > 0 &&
          std::string(head).rfind("HTTP/1.1 503", 0) == 0) {
        ++refused;
      }
    }
  }
  EXPECT_GE(refused, 1) << "of 40 idle connections against a cap of 8";
  EXPECT_EQ(timed_health().first, 200);
}

TEST_F(HostileClients, ARequestHeadThatDoesNotArriveInTimeIsAnswered408) {
  start({"--request-timeout", "1"});
  const int sock = connect_to(server_->port());
  ASSERT_TRUE(send_text(sock, "GET /v1/health HTTP/1.1\r\nHost: x\r\n"));
  const auto start_time = Clock::now();
  std::atomic<bool> stop{false};
  std::thread drip([&] {
    while (!stop && send_text(sock, "X-Slow: a\r\n")) std::this_thread::sleep_for(300ms);
  });
  const std::string answer = read_all(sock);
  const double seconds = std::chrono::duration<double>(Clock::now() - start_time).count();
  stop = true;
  drip.join();
  ::close(sock);
  EXPECT_EQ(status_of(answer), 408) << answer;
  // 1 s of deadline; the bound, 5 s, allows for a loaded machine.
  EXPECT_LT(seconds, 5.0);
}

TEST_F(HostileClients, TooManyOrTooLargeHeadersAreAnswered431BeforeTheyAreAllRead) {
  start();
  std::string many = "GET /v1/health HTTP/1.1\r\nHost: x\r\n";
  for (int i = 0; i < 200; ++i) many += "X-" + std::to_string(i) + ": a\r\n";
  EXPECT_EQ(status_of(raw_exchange(server_->port(), many + "\r\n")), 431);
  // 21 MB of headers were once read before the 401: now the server stops at 64 KiB.
  std::string large = "GET /v1/sweeps HTTP/1.1\r\nHost: x\r\n";
  for (int i = 0; i < 20; ++i)
    large += "X-" + std::to_string(i) + ": " + std::string(4000, 'a') + "\r\n";
  EXPECT_EQ(status_of(raw_exchange(server_->port(), large + "\r\n")), 431);
  EXPECT_EQ(timed_health().first, 200);
}

TEST_F(HostileClients, AChunkedBodyOverTheLimitIsAnswered413) {
  start();
  const int sock = connect_to(server_->port());
  ASSERT_TRUE(send_text(sock, "POST /v1/sweeps HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " +
                                  kToken +
                                  "\r\nContent-Type: application/json\r\n"
                                  "Transfer-Encoding: chunked\r\n\r\n"));
  // 5 MiB against the 4 MiB limit, in 64 KiB chunks, until the server stops reading.
  const std::string chunk = "10000\r\n" + std::string(0x10000, ' ') + "\r\n";
  for (int i = 0; i < 80 && send_text(sock, chunk); ++i) {
  }
  send_text(sock, "0\r\n\r\n");
  const std::string answer = read_all(sock);
  ::close(sock);
  EXPECT_EQ(status_of(answer), 413) << answer.substr(0, 500);
  EXPECT_EQ(timed_health().first, 200);
}

}  // namespace
