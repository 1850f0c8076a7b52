#pragma once
// cpp-httplib's Server with the limits a public listener needs against slow, idle and
// oversized clients (docs/reliability.md). cpp-httplib 0.11 (Debian 12) offers a timeout
// per read, a body limit for Content-Length bodies, keep-alive counts and a pluggable
// task queue; it has no deadline for a whole request, no cap on connections, on the
// number or size of headers or on chunked bodies, and its reads do not notice stop().
// GuardedServer keeps cpp-httplib's parser, router and writer (process_request) and
// replaces only the connection loop and the socket stream under it.
#include <httplib.h>

#include <atomic>
#include <cstddef>

namespace granudamp::server {

struct ConnectionLimits {
  int threads = 64;           // connections served at once
  int max_connections = 512;  // served and waiting; more are answered 503 at once
  // A request's head and body must arrive within this; the time its handler takes and
  // its answer are not counted.
  double request_timeout_s = 10;
  // While connections wait for a thread, a connection that has not sent its request
  // head within this gives its thread up (slow and idle clients go first).
  double busy_timeout_s = 1;
  double idle_timeout_s = 5;                // keep-alive wait for the next request
  double write_timeout_s = 5;               // for each write of an answer
  std::size_t max_header_bytes = 64 << 10;  // request line and headers together
  int max_header_count = 100;
  std::size_t max_body_bytes = 4 << 20;  // also for chunked bodies
};

// Why the request on this thread could not be read, for the error handler's answer.
enum class ReadRefusal { none, head_too_large, body_too_large, too_slow };

class GuardedServer : public httplib::Server {
 public:
  explicit GuardedServer(const ConnectionLimits& limits);
  // What stopped the current request's reading (call on the thread serving it).
  static ReadRefusal read_refusal();

 private:
  class Queue;
  class GuardedStream;
  bool process_and_close_socket(socket_t sock) override;
  bool stopping() const { return svr_sock_ == INVALID_SOCKET; }

  ConnectionLimits limits_;
  std::atomic<int> waiting_{0};  // accepted connections not yet given a thread
};

}  // namespace granudamp::server
