#pragma once
// cpp-httplib's Server with the limits a public listener needs against slow, idle and
// oversized clients (docs/reliability.md). cpp-httplib 0.11 (Debian 12) offers a timeout
// per read, a body limit for Content-Length bodies, keep-alive counts and a pluggable
// task queue; it has no deadline for a whole request, no cap on connections, on the
// number or size of headers or on chunked bodies, and its reads do not notice stop().
// GuardedServer keeps cpp-httplib's parser, router and writer (process_request) and
// replaces only the connection loop and the socket stream under it. Every request's head
// passes check_framing (request_framing.hpp) before the parser acts on it, and a
// connection is closed after any request whose body was not read to its end. No request
// is answered with a part of its answer: Range is ignored (the whole answer, 200).
#include <httplib.h>
#include <openssl/ssl.h>

#include <atomic>
#include <cstddef>
#include <memory>
#include <string>
#include <string_view>

#include "server/request_framing.hpp"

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
enum class ReadRefusal {
  none,
  head_too_large,  // the head, or one of its lines, over its limit
  uri_too_long,    // the request line over cpp-httplib's line limit
  body_too_large,
  too_slow,
  bad_framing,  // check_framing refused the head: framing_refusal() says why
};

// cpp-httplib refuses a header line over this many bytes (CRLF included) with a 400 and
// reads on; the stream refuses it first (431, or 414 for the request line) and closes.
inline constexpr std::size_t kMaxHeadLineBytes = CPPHTTPLIB_HEADER_MAX_LENGTH;

class GuardedServer : public httplib::Server {
 public:
  explicit GuardedServer(const ConnectionLimits& limits);
  // From now on, connections speak TLS (1.2 or later) with this certificate chain and
  // private key (PEM files); the limits above hold for the handshake too (its time counts
  // against request_timeout_s). Throws Error (refused) naming the file and what is
  // wrong with it (unreadable, not PEM, a key that does not match the certificate).
  void enable_tls(const std::string& certificate_file, const std::string& key_file);
  // What stopped the current request's reading (call on the thread serving it).
  static ReadRefusal read_refusal();
  // Why check_framing refused the current request (read_refusal() == bad_framing).
  static const FramingRefusal& framing_refusal();
  // Whether cpp-httplib parsed the current request's head (false: it refused it, 400).
  static bool head_parsed();
  // cpp-httplib's hooks, hiding its own: the connection is closed (and the answer says
  // Connection: close) after a request that a pre-routing handler answers without reading
  // its body, and after every error answer to a request the stream refused.
  GuardedServer& set_pre_routing_handler(HandlerWithResponse handler);
  GuardedServer& set_error_handler(HandlerWithResponse handler);
  // Serves one request given as its bytes, without a socket, and returns the bytes of
  // the answer: the request path (parser, router, handlers, problem rendering) as the
  // fuzz target sees it (fuzz/http_request_fuzz.cpp).
  std::string answer(std::string_view request);

 private:
  class Queue;
  class GuardedStream;
  class MemoryStream;
  bool process_and_close_socket(socket_t sock) override;
  bool stopping() const { return svr_sock_ == INVALID_SOCKET; }
  // Serves one request on `stream`: process_request with the checks above.
  bool serve_one(httplib::Stream& stream, const Framing& framing, bool last, bool& closed);

  // The TLS handshake on a new connection, within the request deadline: null on failure.
  SSL* accept_tls(socket_t sock) const;

  ConnectionLimits limits_;
  std::unique_ptr<SSL_CTX, void (*)(SSL_CTX*)> tls_{nullptr, SSL_CTX_free};
  std::atomic<int> waiting_{0};  // accepted connections not yet given a thread
};

}  // namespace granudamp::server
