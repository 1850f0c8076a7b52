// The server around the routes: binding, bearer tokens, Idempotency-Key replay, problem
// answers for what cpp-httplib refuses itself, and the worker pool beside the listener.
#include "server/api_server.hpp"

#include <arpa/inet.h>
#include <sys/socket.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <exception>
#include <functional>
#include <optional>
#include <stdexcept>
#include <thread>

// Before httplib.h: <resolv.h>, which it includes, defines a macro _res that breaks
// Eigen (a parameter of that name), which the engine headers include. (clang-format off:
// include sorting would move it after them.)
// clang-format off
#include "sweeper/design_curves/maps.hpp"
#include "sweeper/optimise/optimisation.hpp"
// clang-format on

#include "engine/error.hpp"
#include "results/digest.hpp"
#include "server/dashboard.hpp"
#include "server/guarded_server.hpp"
#include "server/http_support.hpp"
#include "server/idempotency_keys.hpp"
#include "sweeper/scheduling/scheduler.hpp"

namespace granudamp::server {
namespace {

constexpr std::size_t kMaxIdempotencyKeyLength = 255;
// A repeat of a request that is still running waits this long for its answer, then is
// answered 409; a claim older than kAbandonedClaim_s was left by a server that stopped
// before answering, and is taken over.
constexpr auto kIdempotencyWait = std::chrono::seconds(10);
constexpr double kAbandonedClaim_s = 120;
using Clock = std::chrono::steady_clock;
constexpr int kPoolRestartDelay_s = 1;

// "{id}" -> "([^/]+)", the rest literal: the regex cpp-httplib matches a route with.
std::string route_regex(const std::string& path) {
  std::string regex;
  for (std::size_t i = 0; i < path.size(); ++i) {
    if (path[i] == '{') {
      i = path.find('}', i);
      regex += "([^/]+)";
    } else if (std::string(".+*?()[]^$|\\").find(path[i]) != std::string::npos) {
      regex += std::string("\\") + path[i];
    } else {
      regex += path[i];
    }
  }
  return regex;
}

// Whether `path` is an instance of the route path `route` ("{id}" is any one segment).
bool route_matches(const std::string& route, const std::string& path) {
  std::size_t r = 0, p = 0;
  while (r < route.size() && p < path.size()) {
    if (route[r] == '{') {
      const std::size_t segment_end = path.find('/', p);
      if (segment_end == p) return false;  // an empty segment
      p = segment_end == std::string::npos ? path.size() : segment_end;
      r = route.find('}', r) + 1;
    } else if (route[r++] != path[p++]) {
      return false;
    }
  }
  return r == route.size() && p == path.size();
}

// Compares in time independent of where the strings differ, so that response times do
// not reveal a token's prefix.
bool same_secret(const std::string& a, const std::string& b) {
  unsigned char differ = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i) {
    differ |= static_cast<unsigned char>(a[i] ^ (i < b.size() ? b[i] : 0));
  }
  return differ == 0;
}

std::string instance_of(const httplib::Request& req) {
  return req.path;
}

// A 500 for what a handler did not expect: the cause goes to the server's log only (its
// text may name files or echo the request), the client learns that it was logged.
void send_internal_error(const httplib::Request& req, httplib::Response& res, const char* cause) {
  std::fprintf(stderr, "granudamp serve: %s %s failed: %s\n", req.method.c_str(), req.path.c_str(),
               cause);
  res.headers.clear();
  send_problem(res,
               Problem(500, "internal", "Internal error",
                       "the server failed to answer this request; the cause is in its log"),
               instance_of(req));
}

// Runs `work` (a loop of the server's that ends at `stop`) and starts it over a second
// after a StoreError: a full disk or a store that cannot be written for a while stops
// no reads and ends no server. Returns what else it threw, or null.
std::exception_ptr restarting_on_store_error(const char* what, const std::atomic<bool>& stop,
                                             const std::function<void()>& work) {
  for (;;) {
    try {
      work();
      return nullptr;
    } catch (const results::StoreError& e) {
      std::fprintf(stderr,
                   "granudamp serve: %s stopped on a store error, starting over in %d s: %s\n",
                   what, kPoolRestartDelay_s, e.what());
      for (int i = 0; i < 20 * kPoolRestartDelay_s && !stop.load(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
      if (stop.load()) return nullptr;
    } catch (...) {
      return std::current_exception();
    }
  }
}

// A store fault as the client's answer: a full disk is 507 (nothing was stored; retry
// when there is room), a store that cannot be written 503, a damaged store 500 saying so;
// the file name stays in the log.
void send_store_error(const httplib::Request& req, httplib::Response& res,
                      const results::StoreError& e) {
  if (e.fault() == results::StoreFault::other) return send_internal_error(req, res, e.what());
  std::fprintf(stderr, "granudamp serve: %s %s failed: %s\n", req.method.c_str(), req.path.c_str(),
               e.what());
  res.headers.clear();
  if (e.fault() == results::StoreFault::disk_full) {
    res.set_header("Retry-After", "60");
    return send_problem(res,
                        Problem(507, "insufficient-storage", "Insufficient storage",
                                "the server's disk is full: nothing of this request was stored; "
                                "reads go on, and the same request succeeds once there is room"),
                        instance_of(req));
  }
  if (e.fault() == results::StoreFault::read_only) {
    res.set_header("Retry-After", "60");
    return send_problem(res,
                        Problem(503, "store-read-only", "Store cannot be written",
                                "the server's database cannot be written (a read-only file, "
                                "directory or mount): nothing of this request was stored; "
                                "reads go on, and the same request succeeds once it can be "
                                "written"),
                        instance_of(req));
  }
  send_problem(res,
               Problem(500, "store-damaged", "Store damaged",
                       "what this request reads is damaged in the server's database and is not "
                       "served; the server's log names it"),
               instance_of(req));
}

}  // namespace

std::vector<Route> routes() {
  std::vector<Route> out;
  for (const RouteHandler& r : route_handlers()) out.push_back({r.method, r.path});
  return out;
}

bool is_loopback(const std::string& host) {
  if (host == "localhost" || host == "::1") return true;
  in_addr address{};
  return inet_pton(AF_INET, host.c_str(), &address) == 1 &&
         (ntohl(address.s_addr) >> 24) == 127;
}

namespace {

ConnectionLimits limits_of(const ServeSettings& settings) {
  ConnectionLimits limits;
  limits.threads = settings.http_threads;
  limits.max_connections = settings.max_connections;
  limits.request_timeout_s = settings.request_timeout_s;
  limits.max_body_bytes = settings.max_body_bytes;
  return limits;
}

}  // namespace

struct ApiServer::Impl {
  ServeSettings settings;
  StorePool stores;
  Context context{settings, stores};
  GuardedServer http{limits_of(settings)};
  int port = 0;
  int listening_socket = -1;  // the bound socket (set_socket_options)

  explicit Impl(ServeSettings s) : settings(std::move(s)), stores(settings.db) {}

  bool authorised(const httplib::Request& req) const {
    if (settings.token.empty()) return true;
    if (req.method == "GET" && req.path == "/v1/health") return true;
    if (req.method == "GET" && is_dashboard_path(req.path)) return true;
    const std::string header = req.get_header_value("Authorization");
    const std::string prefix = "Bearer ";
    return header.compare(0, prefix.size(), prefix) == 0 &&
           same_secret(header.substr(prefix.size()), settings.token);
  }

  // Whether `host_port` ("127.0.0.1:8080", "localhost", "[::1]:8080") names this server on
  // loopback: a loopback name and, where a port is given, the bound port.
  bool names_this_server(const std::string& host_port) const {
    std::string host = host_port, port_text;
    const std::size_t colon = host_port.rfind(':');
    if (colon != std::string::npos && host_port.find(']', colon) == std::string::npos) {
      host = host_port.substr(0, colon);
      port_text = host_port.substr(colon + 1);
    }
    if (host.size() > 2 && host.front() == '[' && host.back() == ']') {
      host = host.substr(1, host.size() - 2);
    }
    return is_loopback(host) && (port_text.empty() || port_text == std::to_string(port));
  }

  // On the token-less loopback default any web page the user's browser opens can send
  // requests to the port. A Host that is not a loopback name is the first step of DNS
  // rebinding (a page's own name, resolved to 127.0.0.1); an Origin that is not this
  // server's is a page of another site. Both are refused, 403 (docs/reliability.md).
  std::optional<Problem> foreign_page(const httplib::Request& req) const {
    if (!settings.token.empty()) return std::nullopt;  // a page has no token to send
    if (req.has_header("Host") && !names_this_server(req.get_header_value("Host"))) {
      return Problem(
          403, "foreign-host", "Foreign Host",
          "Host '" + req.get_header_value("Host") +
              "' does not name this server (accepted: 127.0.0.1:" + std::to_string(port) +
              ", localhost:" + std::to_string(port) + " or [::1]:" + std::to_string(port) +
              "; a server reached under another name needs --token)");
    }
    if (req.has_header("Origin")) {
      const std::string origin = req.get_header_value("Origin");
      const std::string scheme = settings.tls_certificate_file.empty() ? "http://" : "https://";
      if (origin.rfind(scheme, 0) != 0 || !names_this_server(origin.substr(scheme.size()))) {
        return Problem(403, "foreign-origin", "Foreign Origin",
                       "a request from the page at Origin '" + origin +
                           "' is refused: without a token this server answers only its own "
                           "pages (accepted: no Origin, or " +
                           scheme + "127.0.0.1:" + std::to_string(port) + ")");
      }
    }
    return std::nullopt;
  }

  // Every body the API reads is JSON; a web page can send text/plain, form data or
  // multipart to any port without asking first (a CORS "simple request"), never JSON.
  static std::optional<Problem> not_json(const httplib::Request& req) {
    const bool has_body = req.has_header("Transfer-Encoding") ||
                          req.get_header_value<std::uint64_t>("Content-Length") > 0;
    if (req.method != "POST" || !has_body) return std::nullopt;
    std::string type = req.get_header_value("Content-Type");
    type = type.substr(0, type.find(';'));
    while (!type.empty() && type.back() == ' ') type.pop_back();
    std::transform(type.begin(), type.end(), type.begin(),
                   [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    if (type == "application/json") return std::nullopt;
    return Problem(415, "unsupported-media-type", "Unsupported media type",
                   "a POST body must be sent as Content-Type: application/json, not '" +
                       req.get_header_value("Content-Type") +
                       "' (curl: -H 'Content-Type: application/json')");
  }

  // Runs a handler, turning what it throws into a problem answer.
  void run(const RouteHandler& route, const httplib::Request& req, httplib::Response& res) {
    try {
      if (std::optional<Problem> unknown = unknown_parameter(req, route)) throw *unknown;
      route.handler(req, res, context);
    } catch (const Problem& p) {
      send_problem(res, p, instance_of(req));
    } catch (const results::StoreError& e) {
      send_store_error(req, res, e);
    } catch (const std::exception& e) {
      send_internal_error(req, res, e.what());
    }
  }

  // A POST with an Idempotency-Key: the key is claimed before the request runs, so that
  // of requests racing with one key exactly one runs; its answer is stored and given again
  // for every repeat, and the same key on another body is refused. A dry run stores
  // nothing and is answered afresh: it claims no key and is never given a stored answer.
  void run_idempotent(const RouteHandler& route, const httplib::Request& req,
                      httplib::Response& res) {
    const std::string key = req.get_header_value("Idempotency-Key");
    if (!req.has_header("Idempotency-Key")) return run(route, req, res);
    if (key.empty() || key.size() > kMaxIdempotencyKeyLength) {
      return send_problem(res,
                          Problem(400, "invalid-header", "Invalid Idempotency-Key",
                                  "the Idempotency-Key header must have 1 to 255 characters"),
                          instance_of(req));
    }
    try {
      if (dry_run(req)) return run(route, req, res);
    } catch (const Problem& p) {
      return send_problem(res, p, instance_of(req));
    }
    const std::string scope = req.method + " " + req.path;
    const std::string request_hash = results::sha256_hex(req.body);
    const auto reused = [&] {
      send_problem(
          res,
          Problem(422, "idempotency-key-reused", "Idempotency-Key reused",
                  "the Idempotency-Key '" + key + "' was used for another request to " + req.path +
                      " (accepted: a new key for a new request, or the same body)"),
          instance_of(req));
    };
    try {
      const Clock::time_point until = Clock::now() + kIdempotencyWait;
      for (;;) {
        StorePool::Lease store = stores.get();
        const KeyClaim claim = claim_key(*store, scope, key, request_hash, kAbandonedClaim_s);
        if (claim.state != KeyClaim::State::mine && claim.answer.request_hash != request_hash) {
          return reused();
        }
        if (claim.state == KeyClaim::State::mine) break;
        if (claim.state == KeyClaim::State::answered) {
          const StoredAnswer& answer = claim.answer;
          res.status = answer.status;
          res.set_content(answer.body,
                          answer.status >= 400 ? "application/problem+json" : "application/json");
          if (!answer.location.empty()) res.set_header("Location", answer.location);
          res.set_header("Idempotent-Replayed", "true");
          return;
        }
        if (Clock::now() >= until) {  // the same request, still running
          res.set_header("Retry-After", "1");
          return send_problem(res,
                              Problem(409, "idempotency-key-in-use", "Idempotency-Key in use",
                                      "a request with the Idempotency-Key '" + key +
                                          "' is still being answered; repeat it in a moment "
                                          "for its answer"),
                              instance_of(req));
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
      }
    } catch (const results::StoreError& e) {
      return send_store_error(req, res, e);
    } catch (const std::exception& e) {
      return send_internal_error(req, res, e.what());
    }
    run(route, req, res);
    try {
      StorePool::Lease store = stores.get();
      if (res.status >= 500) {  // not an answer worth keeping: the repeat may succeed
        release_key(*store, scope, key);
      } else {
        finish_key(*store, scope, key,
                   {request_hash, res.status, res.body, res.get_header_value("Location")});
      }
    } catch (const std::exception& e) {
      std::fprintf(stderr, "granudamp serve: storing the answer for Idempotency-Key %s: %s\n",
                   key.c_str(), e.what());
    }
  }

  // What cpp-httplib answers itself (no route, a body over the limit) as a problem.
  httplib::Server::HandlerResponse on_error(const httplib::Request& req,
                                            httplib::Response& res) {
    if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
    Problem problem(res.status, "http-" + std::to_string(res.status), "HTTP error",
                    "the server could not answer this request");
    if (res.status == 404) {
      std::string allowed;
      for (const RouteHandler& r : route_handlers()) {
        if (route_matches(r.path, req.path)) {
          allowed += (allowed.empty() ? "" : ", ") + r.method;
        }
      }
      if (!allowed.empty()) {
        res.status = 405;
        res.set_header("Allow", allowed);
        problem = Problem(405, "method-not-allowed", "Method not allowed",
                          echoed(req.method) + " is not served on " + echoed(req.path) +
                              " (accepted: " + allowed + ")");
      } else {
        problem = Problem(404, "no-route", "No such resource",
                          "nothing is served at " + echoed(req.path) +
                              " (the routes are listed in GET /v1/openapi.json)");
      }
    } else if (GuardedServer::read_refusal() == ReadRefusal::bad_framing) {
      const FramingRefusal& refusal = GuardedServer::framing_refusal();
      res.status = refusal.status;
      problem = refusal.status == 501
                    ? Problem(501, "not-implemented", "Not implemented", refusal.detail)
                    : Problem(400, "bad-framing", "Bad message framing", refusal.detail);
    } else if (GuardedServer::read_refusal() == ReadRefusal::uri_too_long) {
      res.status = 414;
      problem = Problem(414, "uri-too-long", "URI too long",
                        "the request line is over " + std::to_string(kMaxHeadLineBytes - 2) +
                            " bytes (accepted: shorter paths and queries)");
    } else if (GuardedServer::read_refusal() == ReadRefusal::head_too_large) {
      res.status = 431;
      problem =
          Problem(431, "header-too-large", "Request header fields too large",
                  "the request line and headers are over the limit (accepted: at most " +
                      std::to_string(ConnectionLimits{}.max_header_count) + " headers, " +
                      std::to_string(kMaxHeadLineBytes - 2) + " bytes a line, " +
                      std::to_string(ConnectionLimits{}.max_header_bytes) + " bytes together)");
    } else if (GuardedServer::read_refusal() == ReadRefusal::too_slow) {
      res.status = 408;
      problem = Problem(
          408, "request-timeout", "Request timeout",
          "the request did not arrive within " + number_text(settings.request_timeout_s) + " s");
    } else if (res.status == 400 && !GuardedServer::head_parsed()) {
      problem = Problem(400, "bad-request", "Bad request",
                        "the request line or a header could not be parsed (accepted: "
                        "METHOD /path HTTP/1.1, then Name: value lines, each ending in CRLF)");
    } else if (res.status == 413 || GuardedServer::read_refusal() == ReadRefusal::body_too_large) {
      res.status = 413;
      problem = Problem(413, "body-too-large", "Request body too large",
                        "the body is over the limit of " + std::to_string(settings.max_body_bytes) +
                            " bytes (accepted: smaller documents; a sweep's jobs are expanded "
                            "by the server)");
    }
    send_problem(res, problem, instance_of(req));
    return httplib::Server::HandlerResponse::Handled;
  }

  void install_routes() {
    http.set_payload_max_length(settings.max_body_bytes);
    // Scripts and notebooks keep their connection: let them, rather than closing it after
    // cpp-httplib's default of 5 requests.
    http.set_keep_alive_max_count(100000);
    // An answer goes out as headers, then body: without TCP_NODELAY the body waits for the
    // client's delayed ACK (40 ms on Linux) on every keep-alive request.
    http.set_tcp_nodelay(true);
    http.set_socket_options([this](int sock) {
      int yes = 1;  // what cpp-httplib's default options set
      setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
      listening_socket = sock;
    });
    http.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      // cpp-httplib 0.11 compresses every text or JSON answer for a client that accepts it,
      // with brotli at its slowest quality (11) when "br" is accepted, as browsers do: a
      // 1000-job listing took 10.9 s instead of 0.06 s, uPlot's 51 kB 0.95 s. Answers go
      // out uncompressed (a proxy in front may compress). The request is not const: the
      // library hands its own object to this handler as const.
      const_cast<httplib::Request&>(req).headers.erase("Accept-Encoding");
      if (!authorised(req)) {
        res.set_header("WWW-Authenticate", "Bearer");
        send_problem(res,
                     Problem(401, "unauthorised", "Unauthorised",
                             "this server needs the header Authorization: Bearer <token>"),
                     instance_of(req));
        return httplib::Server::HandlerResponse::Handled;
      }
      if (std::optional<Problem> refused = foreign_page(req)) {
        send_problem(res, *refused, instance_of(req));
        return httplib::Server::HandlerResponse::Handled;
      }
      if (std::optional<Problem> refused = not_json(req)) {
        res.set_header("Accept-Post", "application/json");
        send_problem(res, *refused, instance_of(req));
        return httplib::Server::HandlerResponse::Handled;
      }
      // cpp-httplib reads a POST without Content-Length to the end of the connection,
      // which a keep-alive client never closes: ask for the length instead.
      if (req.method == "POST" && !req.has_header("Content-Length") &&
          !req.has_header("Transfer-Encoding")) {
        send_problem(res,
                     Problem(411, "length-required", "Length required",
                             "a POST needs a Content-Length header, even for an empty body "
                             "(curl: -d '' or --data @FILE)"),
                     instance_of(req));
        return httplib::Server::HandlerResponse::Handled;
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });
    // Without this, cpp-httplib answers an exception that escapes a handler with its text
    // in a header (EXCEPTION_WHAT).
    http.set_exception_handler(
        [](const httplib::Request& req, httplib::Response& res, std::exception_ptr error) {
          std::string cause = "an exception that is not a std::exception";
          try {
            if (error) std::rethrow_exception(error);
          } catch (const std::exception& e) {
            cause = e.what();
          } catch (...) {
          }
          send_internal_error(req, res, cause.c_str());
        });
    http.set_error_handler(httplib::Server::HandlerWithResponse(
        [this](const httplib::Request& req, httplib::Response& res) { return on_error(req, res); }));
    for (const RouteHandler& route : route_handlers()) {
      const std::string pattern = route_regex(route.path);
      if (route.method == "GET") {
        http.Get(pattern, [this, &route](const httplib::Request& req, httplib::Response& res) {
          run(route, req, res);
        });
      } else if (route.method == "POST") {
        http.Post(pattern, [this, &route](const httplib::Request& req, httplib::Response& res) {
          run_idempotent(route, req, res);
        });
      } else {
        throw std::logic_error("a route with method " + route.method);
      }
    }
    register_dashboard(http);
  }
};

ApiServer::ApiServer(ServeSettings settings) : impl_(std::make_unique<Impl>(std::move(settings))) {
  const ServeSettings& s = impl_->settings;
  if (!is_loopback(s.host) && s.token.empty()) {
    throw Error(ErrorKind::refused, "",
                "--host " + s.host + " is not a loopback address, so the server needs a token",
                "--token TOKEN or GRANUDAMP_TOKEN, or --host 127.0.0.1");
  }
  if (!is_loopback(s.host) && s.token.size() < kMinTokenLength) {
    throw Error(ErrorKind::refused, "",
                "--host " + s.host +
                    " is not a loopback address, so the token must have at least " +
                    std::to_string(kMinTokenLength) + " characters (it has " +
                    std::to_string(s.token.size()) + ")",
                "e.g. the output of openssl rand -hex 16");
  }
  if (s.tls_certificate_file.empty() != s.tls_key_file.empty()) {
    throw Error(ErrorKind::refused, "", "TLS needs both --tls-cert and --tls-key",
                "both PEM files, or neither");
  }
  if (!s.tls_certificate_file.empty()) {
    impl_->http.enable_tls(s.tls_certificate_file, s.tls_key_file);
  }
  { results::Store store(s.db); }  // creates or migrates the file now, failing early
  impl_->install_routes();
  if (s.port == 0) {
    impl_->port = impl_->http.bind_to_any_port(s.host);
  } else {
    impl_->port = impl_->http.bind_to_port(s.host, s.port) ? s.port : -1;
  }
  // cpp-httplib listens with a backlog of 5 (fixed when the library was compiled): more
  // clients connecting at once lose their handshakes and stall a second or fail. Linux
  // takes a second listen() on a listening socket as a new backlog.
  if (impl_->port > 0) ::listen(impl_->listening_socket, SOMAXCONN);
  if (impl_->port <= 0) {
    throw std::runtime_error("cannot listen on " + s.host + ":" + std::to_string(s.port) +
                             " (is another server on that port?)");
  }
}

ApiServer::~ApiServer() = default;

std::string ApiServer::answer(std::string_view request) {
  return impl_->http.answer(request);
}

int ApiServer::port() const {
  return impl_->port;
}

void ApiServer::serve(const std::atomic<bool>& stop) {
  std::atomic<bool> pool_stop{false};
  std::exception_ptr pool_error;
  std::atomic<bool> pool_over{false};
  std::thread pool([&] {
    sweeper::RunSettings run;
    run.workers = impl_->settings.workers;
    run.threads_per_job = impl_->settings.threads_per_job;
    run.checkpoint_interval_s = impl_->settings.checkpoint_interval_s;
    run.stop = &pool_stop;
    run.wait_for_work = true;
    sweeper::LocalScheduler local;
    sweeper::Scheduler& scheduler = impl_->settings.scheduler ? *impl_->settings.scheduler : local;
    // The job whose result could not be stored keeps its lease until it expires and is
    // run again once the pool starts over; nothing stored is lost.
    pool_error = restarting_on_store_error(
        "the worker pool", pool_stop, [&] { scheduler.run(impl_->settings.db, 0, run, nullptr); });
    pool_over = true;
  });
  std::thread listener([this] { impl_->http.listen_after_bind(); });
  std::exception_ptr optimiser_error;
  std::thread optimiser([&] {
    optimiser_error = restarting_on_store_error("the optimiser", pool_stop, [&] {
      sweeper::run_optimisation_queue(
          impl_->settings.db, pool_stop, [](std::int64_t id, const std::string& error) {
            std::fprintf(stderr, "granudamp serve: optimisation %lld failed: %s\n",
                         static_cast<long long>(id), error.c_str());
          });
    });
  });
  // The characterisations asked for with POST /v1/maps, one at a time beside the pool.
  std::exception_ptr characteriser_error;
  std::thread characteriser([&] {
    characteriser_error = restarting_on_store_error("the characteriser", pool_stop, [&] {
      sweeper::run_map_requests(impl_->settings.db, pool_stop, impl_->settings.threads_per_job);
    });
  });
  while (!stop.load() && !pool_over.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  impl_->http.stop();  // no new connections; requests in flight finish
  listener.join();
  pool_stop = true;  // running jobs and characterisations go back to queued, optimisations stop
  optimiser.join();
  characteriser.join();
  pool.join();
  if (pool_error) std::rethrow_exception(pool_error);
  if (optimiser_error) std::rethrow_exception(optimiser_error);
  if (characteriser_error) std::rethrow_exception(characteriser_error);
}

}  // namespace granudamp::server
