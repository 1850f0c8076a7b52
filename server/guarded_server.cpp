#include "server/guarded_server.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <openssl/err.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "engine/error.hpp"

namespace granudamp::server {
namespace {

using Clock = std::chrono::steady_clock;

// Waits sleep in slices this long so that stop() and a queue that fills are noticed.
constexpr auto kSlice = std::chrono::milliseconds(50);
// A first request may be on its way from a client that just connected: the grace before
// a connection without bytes yields its thread to waiting ones. A kept-alive connection
// gets kSlice: a client that sends its next request at once is served, not closed on.
constexpr auto kFirstRequestGrace = std::chrono::milliseconds(200);
// Chunk sizes and their line ends around a chunked body of max_body_bytes.
constexpr std::size_t kChunkFramingSlack = 64 << 10;

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

thread_local bool refusing_connection = false;  // set by Queue::enqueue when over the cap
thread_local ReadRefusal current_refusal = ReadRefusal::none;
thread_local FramingRefusal current_framing_refusal;
// Of the request on this thread: whether cpp-httplib parsed its head (setup_request ran),
// whether it declared a body, and whether its connection closes after the answer.
thread_local bool current_head_parsed = false;
thread_local bool current_has_body = false;
thread_local bool current_closes = false;

// The answer says Connection: close (cpp-httplib writes it when the request says so) and
// the connection loop closes after it. The request is not const: cpp-httplib hands its own
// object to its hooks as const.
void close_after_answer(const httplib::Request& req) {
  auto& request = const_cast<httplib::Request&>(req);
  request.headers.erase("Connection");
  request.headers.emplace("Connection", "close");
  current_closes = true;
}

// The answer to a connection over max_connections: written at once, without reading
// the request, without blocking the accepting thread.
void refuse_busy(socket_t sock) {
  static const std::string body =
      R"({"type": "urn:granudamp:problem:too-many-connections", "title": "Too many connections", )"
      R"("status": 503, "detail": "the server holds as many connections as it accepts; retry )"
      R"(after a second"})";
  static const std::string answer =
      "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/problem+json\r\n"
      "Retry-After: 1\r\nConnection: close\r\nContent-Length: " +
      std::to_string(body.size()) + "\r\n\r\n" + body;
  [[maybe_unused]] const ssize_t sent =
      ::send(sock, answer.data(), answer.size(), MSG_DONTWAIT | MSG_NOSIGNAL);
  ::shutdown(sock, SHUT_WR);
}

// After a refusal the client may still be sending what was not read: closing now would
// reset the connection, and a reset can destroy the answer before the client reads it.
// So stop writing, read and drop what comes for a moment, then close (a lingering close).
void linger(socket_t sock) {
  ::shutdown(sock, SHUT_WR);
  const Clock::time_point until = Clock::now() + std::chrono::seconds(1);
  char sink[16384];
  for (std::size_t dropped = 0; Clock::now() < until && dropped < (8u << 20);) {
    pollfd p{sock, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(kSlice.count())) <= 0) continue;
    const ssize_t n = ::recv(sock, sink, sizeof sink, 0);
    if (n <= 0) return;
    dropped += static_cast<std::size_t>(n);
  }
}

}  // namespace

// The task queue cpp-httplib hands each accepted connection to (as a closure that serves
// it): `threads` workers, first come first served, and a cap on what is queued or served.
class GuardedServer::Queue : public httplib::TaskQueue {
 public:
  Queue(int threads, int max_connections, std::atomic<int>& waiting)
      : max_connections_(max_connections), waiting_(waiting) {
    for (int i = 0; i < threads; ++i) workers_.emplace_back([this] { work(); });
  }
  ~Queue() override { shutdown(); }

  void enqueue(std::function<void()> serve) override {
    {
      std::unique_lock lock(mutex_);
      if (static_cast<int>(tasks_.size()) + busy_ < max_connections_ && !shut_) {
        tasks_.push_back(std::move(serve));
        ++waiting_;
        ready_.notify_one();
        return;
      }
    }
    refusing_connection = true;  // serve() answers 503 and closes, without blocking
    serve();
    refusing_connection = false;
  }

  void shutdown() override {
    {
      const std::lock_guard lock(mutex_);
      if (shut_) return;
      shut_ = true;
    }
    ready_.notify_all();
    for (std::thread& t : workers_) t.join();
  }

 private:
  void work() {
    for (;;) {
      std::function<void()> serve;
      {
        std::unique_lock lock(mutex_);
        ready_.wait(lock, [&] { return shut_ || !tasks_.empty(); });
        if (tasks_.empty()) return;  // shut and drained
        serve = std::move(tasks_.front());
        tasks_.pop_front();
        --waiting_;
        ++busy_;
      }
      serve();  // after stop() it closes the connection at once
      const std::lock_guard lock(mutex_);
      --busy_;
    }
  }
  const int max_connections_;
  std::atomic<int>& waiting_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<std::function<void()>> tasks_;
  int busy_ = 0;
  bool shut_ = false;
  std::vector<std::thread> workers_;
};

// A socket stream whose reads end at the request's deadline, at stop(), at the header
// limits and at the body limit; reads are buffered (cpp-httplib reads a head byte by byte).
class GuardedServer::GuardedStream : public httplib::Stream {
 public:
  // `tls`: the connection's TLS session (null: plain HTTP), owned by the caller.
  GuardedStream(socket_t sock, const GuardedServer& server, SSL* tls)
      : sock_(sock), server_(server), tls_(tls) {}

  // Waits for the next request's first byte until `until`; false (close the connection)
  // on timeout, on stop, on a closed socket, or when connections wait for a thread and
  // this one has had its grace.
  bool wait_for_request(Clock::time_point until, Clock::duration grace) {
    if (buffered() > 0 || tls_pending()) return true;
    const Clock::time_point start = Clock::now();
    for (;;) {
      const Clock::time_point now = Clock::now();
      if (now >= until || server_.stopping()) return false;
      // Bytes already there are served before the connection is given up for a waiting
      // one: closing it then would leave a request that was sent without an answer.
      const bool yield = server_.waiting_ > 0 && now - start >= grace;
      const int ready = poll_for(POLLIN, yield ? now : std::min(until, now + kSlice));
      if (ready < 0) return false;
      if (ready > 0) return true;
      if (yield) return false;
    }
  }

  void begin_request() {
    request_start_ = Clock::now();
    deadline_ = request_start_ + seconds(server_.limits_.request_timeout_s);
    in_head_ = true;
    head_bytes_ = body_bytes_ = head_lines_ = line_length_ = 0;
    head_.clear();
    framing_ = Framing{};
    current_refusal = ReadRefusal::none;
  }

  // What the head said of the body (valid once the head has been read).
  const Framing& framing() const { return framing_; }
  // Whether the parser read the request to its end: the whole head, and the body as long
  // as its Content-Length says (a chunked body's end is not tracked: its connection
  // closes after the answer).
  bool read_to_end() const {
    if (in_head_) return false;
    if (framing_.content_length) return body_bytes_ == *framing_.content_length;
    return !framing_.chunked && body_bytes_ == 0;
  }

  bool is_readable() const override { return buffered() > 0 || tls_pending() || wait_readable(); }
  bool is_writable() const override {
    const Clock::time_point until = Clock::now() + seconds(server_.limits_.write_timeout_s);
    for (;;) {
      const Clock::time_point now = Clock::now();
      if (now >= until) return false;
      const int ready = poll_for(POLLOUT, until);
      if (ready != 0) return ready > 0;
    }
  }

  ssize_t read(char* ptr, size_t size) override {
    if (buffered() == 0) {
      const ssize_t n = tls_ ? receive_tls() : receive_plain();
      if (n <= 0) return n;
      begin_ = 0;
      end_ = static_cast<std::size_t>(n);
    }
    const std::size_t n = std::min(size, buffered());
    if (!account(buffer_ + begin_, n)) return -1;
    std::memcpy(ptr, buffer_ + begin_, n);
    begin_ += n;
    return static_cast<ssize_t>(n);
  }

  ssize_t write(const char* ptr, size_t size) override {
    if (!tls_) return is_writable() ? ::send(sock_, ptr, size, MSG_NOSIGNAL) : -1;
    // The socket is non-blocking under TLS: SSL_write says what it waits for.
    for (;;) {
      const int n = SSL_write(tls_, ptr, static_cast<int>(std::min<size_t>(size, 1 << 30)));
      if (n > 0) return n;
      const int error = SSL_get_error(tls_, n);
      if (error == SSL_ERROR_WANT_WRITE && is_writable()) continue;
      if (error == SSL_ERROR_WANT_READ && wait_readable()) continue;
      return -1;
    }
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    address_of(::getpeername, ip, port);
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    address_of(::getsockname, ip, port);
  }
  socket_t socket() const override { return sock_; }

 private:
  std::size_t buffered() const { return end_ - begin_; }
  bool tls_pending() const { return tls_ != nullptr && SSL_has_pending(tls_) == 1; }

  ssize_t receive_plain() {
    if (!wait_readable()) return -1;
    return ::recv(sock_, buffer_, sizeof buffer_, 0);
  }
  // A TLS record arrives in pieces like any bytes: SSL_read on the non-blocking socket
  // answers "want read" until the record is whole, and the waits keep their deadlines.
  ssize_t receive_tls() {
    for (;;) {
      if (!tls_pending() && !wait_readable()) return -1;
      const int n = SSL_read(tls_, buffer_, sizeof buffer_);
      if (n > 0) return n;
      const int error = SSL_get_error(tls_, n);
      if (error == SSL_ERROR_WANT_READ) continue;
      if (error == SSL_ERROR_WANT_WRITE && is_writable()) continue;
      return error == SSL_ERROR_ZERO_RETURN ? 0 : -1;
    }
  }

  // poll() on the socket until `until`, at most one slice: >0 ready, 0 not yet, <0 error.
  int poll_for(short events, Clock::time_point until) const {
    pollfd p{sock_, events, 0};
    const auto wait = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now());
    const int ms = static_cast<int>(std::clamp<long>(wait.count(), 0, kSlice.count()));
    const int ready = ::poll(&p, 1, ms);
    if (ready > 0 && (p.revents & (POLLERR | POLLNVAL)) != 0) return -1;
    return ready;
  }

  // Readable before the request's deadline (shorter for a head while others wait),
  // before a read timeout and before stop().
  bool wait_readable() const {
    const ConnectionLimits& limits = server_.limits_;
    const Clock::time_point read_until = Clock::now() + seconds(limits.request_timeout_s);
    for (;;) {
      Clock::time_point until = std::min(deadline_, read_until);
      if (in_head_ && server_.waiting_ > 0) {
        until = std::min(until, request_start_ + seconds(limits.busy_timeout_s));
      }
      const Clock::time_point now = Clock::now();
      if (server_.stopping() || now >= until) {
        current_refusal = ReadRefusal::too_slow;
        return false;
      }
      const int ready = poll_for(POLLIN, until);
      if (ready != 0) return ready > 0;
    }
  }

  // Counts the bytes handed to the parser: the head (until its empty line) against the
  // header limits, what follows against the body limit. False refuses the read.
  bool account(const char* bytes, std::size_t n) {
    const ConnectionLimits& limits = server_.limits_;
    const bool was_in_head = in_head_;
    std::size_t i = 0;
    for (; i < n && in_head_; ++i) {
      ++head_bytes_;
      if (bytes[i] == '\n') {
        // A line cpp-httplib would skip unparsed (it ends lines at CRLF only).
        if (head_.empty() || head_.back() != '\r') {
          current_framing_refusal = {400,
                                     "a line of the head ends in LF without CR "
                                     "(accepted: lines ending in CRLF, RFC 9112 2.2)"};
          current_refusal = ReadRefusal::bad_framing;
          return false;
        }
        ++head_lines_;
        if (head_lines_ == 1) {
          const std::string_view request_line = std::string_view(head_).substr(0, head_.size() - 1);
          // Not a failed read: cpp-httplib answers nothing to a request line it could not
          // read, but refuses one with an unknown method itself (400), which the error
          // handler then answers as this refusal (501).
          if (std::optional<FramingRefusal> refusal = check_request_line(request_line)) {
            current_framing_refusal = std::move(*refusal);
            current_refusal = ReadRefusal::bad_framing;
          }
        }
        if (line_length_ == 0) in_head_ = false;  // the empty line that ends the head
        line_length_ = 0;
      } else if (bytes[i] != '\r') {
        ++line_length_;
      }
      if (head_bytes_ <= limits.max_header_bytes) head_ += bytes[i];
      if (line_length_ + 2 > kMaxHeadLineBytes) {
        current_refusal =
            head_lines_ == 0 ? ReadRefusal::uri_too_long : ReadRefusal::head_too_large;
        return false;
      }
    }
    // The request line, the headers and the empty line.
    if (head_bytes_ > limits.max_header_bytes ||
        head_lines_ > static_cast<std::size_t>(limits.max_header_count) + 2) {
      current_refusal = ReadRefusal::head_too_large;
      return false;
    }
    if (was_in_head && !in_head_) {
      // The head ended within these bytes: check it before the parser takes its last line.
      if (std::optional<FramingRefusal> refusal = check_framing(head_, framing_)) {
        current_framing_refusal = std::move(*refusal);
        current_refusal = ReadRefusal::bad_framing;
        return false;
      }
    }
    body_bytes_ += n - i;
    if (body_bytes_ > limits.max_body_bytes + kChunkFramingSlack) {
      current_refusal = ReadRefusal::body_too_large;
      return false;
    }
    return true;
  }

  template <class GetName>
  void address_of(GetName get_name, std::string& ip, int& port) const {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    ip.clear();
    port = 0;
    if (get_name(sock_, reinterpret_cast<sockaddr*>(&address), &length) != 0) return;
    char text[INET6_ADDRSTRLEN] = {};
    if (address.ss_family == AF_INET) {
      const auto* v4 = reinterpret_cast<const sockaddr_in*>(&address);
      ::inet_ntop(AF_INET, &v4->sin_addr, text, sizeof text);
      port = ntohs(v4->sin_port);
    } else if (address.ss_family == AF_INET6) {
      const auto* v6 = reinterpret_cast<const sockaddr_in6*>(&address);
      ::inet_ntop(AF_INET6, &v6->sin6_addr, text, sizeof text);
      port = ntohs(v6->sin6_port);
    }
    ip = text;
  }

  socket_t sock_;
  const GuardedServer& server_;
  SSL* tls_;
  char buffer_[4096];
  std::size_t begin_ = 0, end_ = 0;
  Clock::time_point request_start_ = Clock::now(), deadline_ = Clock::now();
  bool in_head_ = true;
  std::size_t head_bytes_ = 0, body_bytes_ = 0, head_lines_ = 0, line_length_ = 0;
  std::string head_;  // the head as read, up to max_header_bytes
  Framing framing_;
};

// A request's bytes in, the answer's bytes out: the stream answer() serves.
class GuardedServer::MemoryStream : public httplib::Stream {
 public:
  explicit MemoryStream(std::string_view request) : request_(request) {}
  bool is_readable() const override { return read_ < request_.size(); }
  bool is_writable() const override { return true; }
  ssize_t read(char* ptr, size_t size) override {
    const std::size_t n = std::min(size, request_.size() - read_);
    std::memcpy(ptr, request_.data() + read_, n);
    read_ += n;
    return static_cast<ssize_t>(n);
  }
  ssize_t write(const char* ptr, size_t size) override {
    written_.append(ptr, size);
    return static_cast<ssize_t>(size);
  }
  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 0;
  }
  void get_local_ip_and_port(std::string& ip, int& port) const override {
    ip = "127.0.0.1";
    port = 0;
  }
  socket_t socket() const override { return INVALID_SOCKET; }
  const std::string& written() const { return written_; }

 private:
  std::string_view request_;
  std::size_t read_ = 0;
  std::string written_;
};

std::string GuardedServer::answer(std::string_view request) {
  MemoryStream stream(request);
  current_refusal = ReadRefusal::none;
  bool closed = false;
  serve_one(stream, Framing{}, true, closed);
  return stream.written();
}

bool GuardedServer::serve_one(httplib::Stream& stream, const Framing& framing, bool last,
                              bool& closed) {
  current_head_parsed = current_has_body = current_closes = false;
  // `framing` is filled as the stream reads the head, which is over when this runs.
  return process_request(stream, last, closed, [&framing](httplib::Request& req) {
    current_head_parsed = true;
    current_has_body = framing.chunked || framing.content_length.value_or(0) > 0;
    // Ranges are served nowhere: cpp-httplib would cut any answer, an error's or a JSON
    // document's, into the parts asked for (2,000 overlapping ranges of a 51 kB file
    // made 68 MB) and answer 200 with a part. RFC 9110 14.2 lets a server ignore Range.
    req.ranges.clear();
    for (const std::string& name : framing.empty_headers) {
      if (!req.has_header(name.c_str())) req.headers.emplace(name, "");
    }
    if (framing.chunked) close_after_answer(req);
  });
}

GuardedServer& GuardedServer::set_pre_routing_handler(HandlerWithResponse handler) {
  httplib::Server::set_pre_routing_handler(
      [handler = std::move(handler)](const httplib::Request& req, httplib::Response& res) {
        const HandlerResponse handled = handler(req, res);
        // Answered before its body was read: the body would be taken for the next request.
        if (handled == HandlerResponse::Handled && current_has_body) close_after_answer(req);
        return handled;
      });
  return *this;
}

GuardedServer& GuardedServer::set_error_handler(HandlerWithResponse handler) {
  httplib::Server::set_error_handler(HandlerWithResponse(
      [handler = std::move(handler)](const httplib::Request& req, httplib::Response& res) {
        // Before cpp-httplib applies the Range of a request it refused before setup_request.
        const_cast<httplib::Request&>(req).ranges.clear();
        if (current_refusal != ReadRefusal::none || !current_head_parsed) close_after_answer(req);
        return handler(req, res);
      }));
  return *this;
}

GuardedServer::GuardedServer(const ConnectionLimits& limits) : limits_(limits) {
  set_payload_max_length(limits_.max_body_bytes);
  new_task_queue = [this] { return new Queue(limits_.threads, limits_.max_connections, waiting_); };
}

namespace {

std::string openssl_error() {
  const unsigned long code = ERR_get_error();
  if (code == 0) return "no detail from OpenSSL";
  char text[256];
  ERR_error_string_n(code, text, sizeof text);
  ERR_clear_error();
  return text;
}

}  // namespace

void GuardedServer::enable_tls(const std::string& certificate_file, const std::string& key_file) {
  std::unique_ptr<SSL_CTX, void (*)(SSL_CTX*)> context(SSL_CTX_new(TLS_server_method()),
                                                       SSL_CTX_free);
  if (!context) throw std::runtime_error("cannot set up TLS: " + openssl_error());
  SSL_CTX_set_min_proto_version(context.get(), TLS1_2_VERSION);
  SSL_CTX_set_mode(context.get(),
                   SSL_MODE_ENABLE_PARTIAL_WRITE | SSL_MODE_ACCEPT_MOVING_WRITE_BUFFER);
  if (SSL_CTX_use_certificate_chain_file(context.get(), certificate_file.c_str()) != 1) {
    throw Error(ErrorKind::refused, "",
                "--tls-cert " + certificate_file + ": cannot be read as a PEM certificate chain (" +
                    openssl_error() + ")",
                "a PEM certificate chain file");
  }
  if (SSL_CTX_use_PrivateKey_file(context.get(), key_file.c_str(), SSL_FILETYPE_PEM) != 1) {
    throw Error(
        ErrorKind::refused, "",
        "--tls-key " + key_file + ": cannot be read as a PEM private key (" + openssl_error() + ")",
        "a PEM private key file");
  }
  if (SSL_CTX_check_private_key(context.get()) != 1) {
    throw Error(ErrorKind::refused, "",
                "--tls-key " + key_file + " is not the key of --tls-cert " + certificate_file +
                    " (" + openssl_error() + ")",
                "the private key the certificate was made for");
  }
  tls_ = std::move(context);
}

SSL* GuardedServer::accept_tls(socket_t sock) const {
  ::fcntl(sock, F_SETFL, ::fcntl(sock, F_GETFL) | O_NONBLOCK);
  SSL* tls = SSL_new(tls_.get());
  if (tls == nullptr || SSL_set_fd(tls, sock) != 1) {
    SSL_free(tls);
    return nullptr;
  }
  const Clock::time_point until = Clock::now() + seconds(limits_.request_timeout_s);
  for (;;) {
    const int done = SSL_accept(tls);
    if (done == 1) return tls;
    const int error = SSL_get_error(tls, done);
    if ((error != SSL_ERROR_WANT_READ && error != SSL_ERROR_WANT_WRITE) || stopping() ||
        Clock::now() >= until) {
      ERR_clear_error();
      SSL_free(tls);
      return nullptr;
    }
    pollfd p{sock, static_cast<short>(error == SSL_ERROR_WANT_READ ? POLLIN : POLLOUT), 0};
    ::poll(&p, 1, static_cast<int>(kSlice.count()));
  }
}

ReadRefusal GuardedServer::read_refusal() {
  return current_refusal;
}

const FramingRefusal& GuardedServer::framing_refusal() {
  return current_framing_refusal;
}

bool GuardedServer::head_parsed() {
  return current_head_parsed;
}

// The keep-alive loop of cpp-httplib's process_server_socket, with the waits above.
bool GuardedServer::process_and_close_socket(socket_t sock) {
  if (refusing_connection) {
    if (!tls_) refuse_busy(sock);  // a TLS client would need a handshake to read it
    ::close(sock);
    return false;
  }
  const std::unique_ptr<SSL, void (*)(SSL*)> tls(tls_ ? accept_tls(sock) : nullptr, SSL_free);
  if (tls_ && !tls) {
    ::close(sock);
    return false;
  }
  GuardedStream stream(sock, *this, tls.get());
  bool unread = false;
  for (std::size_t served = 0; served < keep_alive_max_count_; ++served) {
    const bool first = served == 0;
    const Clock::time_point until =
        Clock::now() + seconds(first ? limits_.request_timeout_s : limits_.idle_timeout_s);
    if (!stream.wait_for_request(
            until, first ? Clock::duration(kFirstRequestGrace) : Clock::duration(kSlice))) {
      break;
    }
    stream.begin_request();
    // While connections wait for a thread this one is given up after its answer, and the
    // answer says so (Connection: close): a client told nothing would send its next request
    // on a connection closed under it and get no answer (a POST is not retried).
    const bool last = served + 1 == keep_alive_max_count_ || stopping() || waiting_ > 0;
    bool closed = false;
    const bool served_one = serve_one(stream, stream.framing(), last, closed);
    // What follows a request that was refused, or not read to its end, is not a request.
    unread = current_refusal != ReadRefusal::none || !current_head_parsed || !stream.read_to_end();
    if (!served_one || closed || last || unread || current_closes) break;
  }
  if (unread && !stopping()) linger(sock);
  current_refusal = ReadRefusal::none;
  if (tls) SSL_shutdown(tls.get());  // close_notify, without waiting for the client's
  ::shutdown(sock, SHUT_RDWR);
  ::close(sock);
  return true;
}

}  // namespace granudamp::server
