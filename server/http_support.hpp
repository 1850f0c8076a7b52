#pragma once
// What the server's implementation files share (internal to server/): problems (RFC 9457
// error answers), the pool of store connections and the request helpers.
#include <httplib.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/error.hpp"
#include "results/store.hpp"
#include "server/api_server.hpp"

namespace granudamp::server {

using json = nlohmann::json;

// One offending field of a request: where (a JSON pointer into the body, or a query
// parameter's name) and what is wrong with it, including what would be accepted.
struct FieldError {
  FieldError(std::string pointer_, std::string parameter_, std::string detail_,
             std::string accepted_ = "")
      : pointer(std::move(pointer_)),
        parameter(std::move(parameter_)),
        detail(std::move(detail_)),
        accepted(std::move(accepted_)) {}
  std::string pointer;    // "/axes/1/path"; "" when the whole body is at fault
  std::string parameter;  // "page_size" for a query parameter; "" otherwise
  std::string detail;     // what is wrong, and what would be accepted
  std::string accepted;   // what would be accepted, alone; "" when detail alone says it
};

// An Error's fields as problem+json errors[], one per field, read from the Error as data.
std::vector<FieldError> field_errors(const Error& e);

// An answer lists at most this many errors[], and each of its texts (the detail, an
// error's detail or accepted) has at most this many bytes: a body of 100,000 unknown keys
// once answered 32 MB, one error per key (docs/api.md "Errors"). An error's pointer or
// parameter is cut at kMaxEchoedPointerChars code points, and what a message echoes of
// the request (a value, a path, a name) at kMaxEchoedChars (engine/error.hpp).
inline constexpr std::size_t kMaxListedErrors = 100;
inline constexpr std::size_t kMaxDetailBytes = 16 << 10;

// An error answer: thrown by a handler, written as application/problem+json.
class Problem : public std::runtime_error {
 public:
  // `slug` names the kind ("invalid-document"); it becomes the type URI
  // urn:granudamp:problem:<slug>. Errors and detail over the limits above are cut, saying
  // how many were left out.
  Problem(int status_code, std::string kind, std::string title_text, std::string detail_text,
          std::vector<FieldError> field_errors = {});
  int status;
  std::string slug, title, detail;
  std::vector<FieldError> errors;
};

// A query parameter the server cannot use (400 invalid-parameter): the detail and the one
// errors[] entry are rendered from one field, message and accepted, as an Error's are.
Problem invalid_parameter(const std::string& parameter, const std::string& message,
                          const std::string& accepted);

double now_unix_s();

// The problem document for `problem`, answering the request at `instance`.
json problem_json(const Problem& problem, const std::string& instance);
// `body` as the answers write it: indented (`indent` spaces; -1: on one line, for large
// column arrays), invalid UTF-8 replaced by U+FFFD.
std::string json_text(const json& body, int indent = 2);
void send_problem(httplib::Response& res, const Problem& problem, const std::string& instance);
void send_json(httplib::Response& res, int status, const json& body, int indent = 2);

// One Store (SQLite connection) per request at a time; connections are kept for reuse.
class StorePool {
 public:
  explicit StorePool(std::string path) : path_(std::move(path)) {}
  class Lease {
   public:
    Lease(StorePool& pool, std::unique_ptr<results::Store> store)
        : pool_(pool), store_(std::move(store)) {}
    ~Lease() { pool_.give_back(std::move(store_)); }
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    results::Store& operator*() { return *store_; }
    results::Store* operator->() { return store_.get(); }

   private:
    StorePool& pool_;
    std::unique_ptr<results::Store> store_;
  };
  Lease get();
  const std::string& path() const { return path_; }

 private:
  void give_back(std::unique_ptr<results::Store> store);
  std::string path_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<results::Store>> idle_;
};

// What every handler gets.
struct Context {
  const ServeSettings& settings;
  StorePool& stores;
};

using Handler = std::function<void(const httplib::Request&, httplib::Response&, Context&)>;

// A route with its handler. `path` is the OpenAPI form; "{name}" matches one segment,
// handed to the handler as req.matches[1], [2], ...
struct RouteHandler {
  std::string method;
  std::string path;
  Handler handler;
  // The query parameters the route reads; any other, or one given twice, is a 400 naming
  // it before the handler runs. any_parameter: the handler checks them itself (/v1/results
  // filters by any column).
  std::vector<std::string> parameters = {};
  bool any_parameter = false;
};
// The 400 for a query parameter `route` does not read, or one given twice; nullopt if none.
std::optional<Problem> unknown_parameter(const httplib::Request& req, const RouteHandler& route);
// ?dry_run: true (check and estimate, store nothing) or false (the default); any other
// value is a 400 naming it.
bool dry_run(const httplib::Request& req);
// Every route of the API (routes.cpp).
const std::vector<RouteHandler>& route_handlers();

// Request helpers; each throws a Problem naming what is wrong.
// The body, parsed once (the document then goes down as it is: sweeper::description_of),
// refused before anything reads it where it names a file (granules.packing_file).
json parse_body(const httplib::Request& req);
// The path segment `index` as a positive id; 404 naming `what` ("sweep") otherwise.
std::int64_t path_id(const httplib::Request& req, int index, const std::string& what);
// A query parameter as a positive id, nullopt if absent; 400 if it is not one.
std::optional<std::int64_t> query_id(const httplib::Request& req, const std::string& name);

// Pagination: page_size (1-1000, default 100) and the opaque page_token.
struct Page {
  int size = 100;
  std::int64_t after_id = 0;
};
Page page_of(const httplib::Request& req);
// The token for the page after the one that ended at `last_id`; null when the page was
// not full (nothing follows).
json next_page_token(std::int64_t last_id, std::size_t returned, const Page& page);

}  // namespace granudamp::server
