#pragma once
// The HTTP API of granudamp serve (docs/api.md): JSON under /v1 on cpp-httplib, over the
// same store and worker pool as granudamp sweep. This header keeps cpp-httplib and
// nlohmann-json out of its includers.
#include <atomic>
#include <cstddef>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "sweeper/scheduling/scheduler.hpp"

namespace granudamp::server {

struct ServeSettings {
  std::string db = "granudamp.sqlite";
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: any free port (ApiServer::port says which)
  int workers = 1;
  int threads_per_job = 1;
  // Wall time between two checkpoints of a running job (sweeper::RunSettings); SIGTERM of
  // the server writes one too.
  double checkpoint_interval_s = 300;
  // Required for any host but loopback, and then of kMinTokenLength characters or more;
  // when set, every request but GET /v1/health needs "Authorization: Bearer <token>".
  std::string token;
  // PEM files: both set, the server speaks HTTPS only (docs/reliability.md "TLS and tokens").
  std::string tls_certificate_file;
  std::string tls_key_file;
  std::size_t max_body_bytes = 4 << 20;  // Content-Length and chunked bodies alike
  int http_threads = 64;  // connections served at once (each keep-alive client holds one)
  // Runs what is queued (sweep 0, wait_for_work); null: a LocalScheduler of `workers`.
  std::shared_ptr<sweeper::Scheduler> scheduler;
  int max_connections = 512;      // served and waiting; more are answered 503
  double request_timeout_s = 10;  // for a request's head and body to arrive
  // The most jobs one POST may queue (a sweep's expansion, counted before it is made);
  // a description's own max_jobs above it is refused with 413.
  int max_jobs_per_request = 10000;
};

// The shortest token a server off loopback accepts: 16 characters of a random token
// (openssl rand -hex 16 gives 32) are far beyond guessing over a network.
inline constexpr std::size_t kMinTokenLength = 16;

// A route as served and as the OpenAPI document names it ("/v1/sweeps/{id}").
struct Route {
  std::string method;
  std::string path;
};
// Every route the server answers, in the order registered.
std::vector<Route> routes();

// True for 127.0.0.0/8, ::1 and localhost.
bool is_loopback(const std::string& host);

class ApiServer {
 public:
  // Opens (and migrates) the store and binds the socket. Throws Error (refused) for
  // settings that are refused (a non-loopback host without a token or with a short one,
  // a TLS certificate or key that cannot be used, one of the two without the other) and
  // std::runtime_error if the address cannot be bound.
  explicit ApiServer(ServeSettings settings);
  ~ApiServer();
  ApiServer(const ApiServer&) = delete;
  ApiServer& operator=(const ApiServer&) = delete;

  int port() const;  // the bound port

  // Serves requests and runs queued jobs until `stop` is raised; then stops accepting
  // requests, lets the requests in flight finish, cancels the running jobs back to
  // queued (the next start resumes them) and returns. Throws if the store fails.
  void serve(const std::atomic<bool>& stop);

  // Answers one request given as its bytes (HTTP/1.1), without a socket and without the
  // worker pool: what the request-path fuzz target drives (fuzz/http_request_fuzz.cpp).
  std::string answer(std::string_view request);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace granudamp::server
