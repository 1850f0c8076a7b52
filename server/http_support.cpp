#include "server/http_support.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>

#include "engine/error.hpp"
#include "engine/io/json_text.hpp"

namespace granudamp::server {
namespace {

constexpr int kMaxPageSize = 1000;

// A positive decimal integer, or nullopt.
std::optional<std::int64_t> positive_integer(const std::string& text) {
  std::int64_t value = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || value <= 0) return std::nullopt;
  return value;
}

}  // namespace

std::optional<Problem> unknown_parameter(const httplib::Request& req, const RouteHandler& route) {
  if (route.any_parameter) return std::nullopt;
  for (const auto& [name, value] : req.params) {
    const bool read =
        std::find(route.parameters.begin(), route.parameters.end(), name) != route.parameters.end();
    std::string accepted;
    for (const std::string& p : route.parameters) accepted += (accepted.empty() ? "" : ", ") + p;
    if (!read) {
      return invalid_parameter(
          name, echoed(name) + " is not a query parameter of " + route.method + " " + route.path,
          accepted.empty() ? "no query parameters" : accepted);
    }
    if (req.params.count(name) > 1) {
      return invalid_parameter(name, echoed(name) + " is given more than once",
                               echoed(name) + " once");
    }
  }
  return std::nullopt;
}

bool dry_run(const httplib::Request& req) {
  if (!req.has_param("dry_run")) return false;
  const std::string value = req.get_param_value("dry_run");
  if (value == "true") return true;
  if (value == "false") return false;
  throw invalid_parameter("dry_run", "dry_run=" + echoed(value) + " is not a truth value",
                          "true (check and estimate, queue nothing) or false");
}

double now_unix_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::vector<FieldError> field_errors(const Error& e) {
  std::vector<FieldError> errors;
  for (const ErrorField& f : e.fields()) {
    errors.push_back({f.pointer, "", render_fields({f}, false), f.accepted});
  }
  return errors;
}

Problem::Problem(int status_code, std::string kind, std::string title_text, std::string detail_text,
                 std::vector<FieldError> field_errors)
    : std::runtime_error(detail_text),
      status(status_code),
      slug(std::move(kind)),
      title(std::move(title_text)),
      detail(std::move(detail_text)),
      errors(std::move(field_errors)) {
  if (errors.size() > kMaxListedErrors) {
    const std::size_t left_out = errors.size() - kMaxListedErrors;
    errors.erase(errors.begin() + static_cast<std::ptrdiff_t>(kMaxListedErrors), errors.end());
    errors.push_back({"", "", std::to_string(left_out) + " more errors are not listed"});
  }
  // A text echoing the request (a pointer, a path of 300,000 parts) is cut as well.
  const auto cut = [](std::string& text) {
    if (text.size() <= kMaxDetailBytes) return;
    const std::size_t left_out = text.size() - kMaxDetailBytes;
    text.resize(kMaxDetailBytes);
    text += " ... (" + std::to_string(left_out) + " more bytes are not shown)";
  };
  cut(detail);
  for (FieldError& e : errors) {
    // A pointer or a parameter's name this long names nothing the server reads (its
    // fields' are far shorter): cut as a message echoes it (engine/error.hpp).
    e.pointer = echoed(e.pointer, kMaxEchoedPointerChars);
    e.parameter = echoed(e.parameter, kMaxEchoedPointerChars);
    cut(e.detail);
    cut(e.accepted);
  }
}

Problem invalid_parameter(const std::string& parameter, const std::string& message,
                          const std::string& accepted) {
  const std::string detail = render_fields({{"", message, accepted}}, false);
  return Problem(400, "invalid-parameter", "Invalid query parameter", detail,
                 {{"", parameter, detail, accepted}});
}

json problem_json(const Problem& problem, const std::string& instance) {
  json body = {{"type", "urn:granudamp:problem:" + problem.slug},
               {"title", problem.title},
               {"status", problem.status},
               {"detail", problem.detail},
               {"instance", instance}};
  if (!problem.errors.empty()) {
    json errors = json::array();
    for (const FieldError& e : problem.errors) {
      json error = {{"detail", e.detail}};
      if (!e.accepted.empty()) error["accepted"] = e.accepted;
      if (!e.parameter.empty()) {
        error["parameter"] = e.parameter;
      } else {
        error["pointer"] = e.pointer;
      }
      errors.push_back(std::move(error));
    }
    body["errors"] = std::move(errors);
  }
  return body;
}

std::string json_text(const json& body, int indent) {
  // A request's path, headers and values are echoed into answers and need not be UTF-8:
  // an invalid byte is written as U+FFFD instead of ending the answer with an exception.
  return body.dump(indent, ' ', false, json::error_handler_t::replace) + "\n";
}

void send_problem(httplib::Response& res, const Problem& problem, const std::string& instance) {
  res.status = problem.status;
  res.set_content(json_text(problem_json(problem, instance)), "application/problem+json");
}

void send_json(httplib::Response& res, int status, const json& body, int indent) {
  res.status = status;
  res.set_content(json_text(body, indent), "application/json");
}

StorePool::Lease StorePool::get() {
  {
    const std::lock_guard lock(mutex_);
    if (!idle_.empty()) {
      std::unique_ptr<results::Store> store = std::move(idle_.back());
      idle_.pop_back();
      return Lease(*this, std::move(store));
    }
  }
  return Lease(*this, std::make_unique<results::Store>(path_));
}

void StorePool::give_back(std::unique_ptr<results::Store> store) {
  if (!store) return;
  const std::lock_guard lock(mutex_);
  idle_.push_back(std::move(store));
}

namespace {

// The first place in `doc` that would make the server read a file: a granules.packing_file
// anywhere (a scene's field, a set override's key, an axis's or a variable's path).
std::optional<std::string> named_file(const json& doc, const std::string& at) {
  constexpr std::string_view kFileField = "packing_file";
  if (doc.is_object()) {
    for (const auto& [key, value] : doc.items()) {
      const std::string here = (json::json_pointer(at) / key).to_string();
      if (key.find(kFileField) != std::string::npos) return here;
      if (key == "path" && value.is_string() &&
          value.get_ref<const std::string&>().find(kFileField) != std::string::npos) {
        return here;
      }
      if (std::optional<std::string> inner = named_file(value, here)) return inner;
    }
  } else if (doc.is_array()) {
    for (std::size_t i = 0; i < doc.size(); ++i) {
      if (std::optional<std::string> inner = named_file(doc[i], at + "/" + std::to_string(i))) {
        return inner;
      }
    }
  }
  return std::nullopt;
}

}  // namespace

json parse_body(const httplib::Request& req) {
  try {
    // The one parse of the body: the document goes down to the sweeper as it is.
    json doc = io::read_json(req.body, "the request body");
    // Before anything reads the document: a path such as /dev/zero or a FIFO would hold
    // the handler (and shutdown) for as long as the file gives bytes or none.
    if (const std::optional<std::string> pointer = named_file(doc, "")) {
      const std::string detail =
          *pointer +
          ": over HTTP the granules cannot come from a packing file (the server "
          "does not read files a client names; accepted: granules.count, mass_kg "
          "or fill_ratio)";
      throw Problem(422, "cannot-run", "The request names a file", detail,
                    {{*pointer, "", detail, "granules.count, mass_kg or fill_ratio"}});
    }
    return doc;
  } catch (const Error& e) {
    throw Problem(400, "malformed-json", "The request body is not JSON",
                  std::string("the body is not a JSON document the server reads: ") + e.what() +
                      " (accepted: one JSON document, RFC 8259, in UTF-8, each key once, at "
                      "most " +
                      std::to_string(io::kMaxJsonDepth) + " levels deep)",
                  field_errors(e));
  }
}

std::int64_t path_id(const httplib::Request& req, int index, const std::string& what) {
  const std::string text = req.matches[static_cast<std::size_t>(index)].str();
  const std::optional<std::int64_t> id = positive_integer(text);
  if (!id) {
    throw Problem(
        404, "not-found", "No such " + what,
        "there is no " + what + " '" + echoed(text) + "' (" + what + " ids are positive integers)");
  }
  return *id;
}

std::optional<std::int64_t> query_id(const httplib::Request& req, const std::string& name) {
  if (!req.has_param(name.c_str())) return std::nullopt;
  const std::string text = req.get_param_value(name.c_str());
  const std::optional<std::int64_t> id = positive_integer(text);
  if (!id) {
    throw invalid_parameter(name, name + "=" + echoed(text) + " is not an id",
                            "a positive integer");
  }
  return id;
}

Page page_of(const httplib::Request& req) {
  Page page;
  if (req.has_param("page_size")) {
    const std::string text = req.get_param_value("page_size");
    const std::optional<std::int64_t> size = positive_integer(text);
    if (!size || *size > kMaxPageSize) {
      throw invalid_parameter("page_size", "page_size=" + text + " is out of range",
                              "an integer from 1 to " + std::to_string(kMaxPageSize));
    }
    page.size = static_cast<int>(*size);
  }
  if (req.has_param("page_token")) {
    // The token is "n" + the last id of the previous page in hex. Clients treat it as
    // opaque, so its form may change.
    const std::string token = req.get_param_value("page_token");
    std::int64_t after = 0;
    const char* begin = token.data() + 1;
    const char* end = token.data() + token.size();
    const auto [stop, ec] = std::from_chars(begin, end, after, 16);
    if (token.size() < 2 || token[0] != 'n' || ec != std::errc() || stop != end || after <= 0) {
      throw invalid_parameter("page_token",
                              "page_token '" + token + "' is not a token this server gave",
                              "the next_page_token of the previous page, unchanged");
    }
    page.after_id = after;
  }
  return page;
}

json next_page_token(std::int64_t last_id, std::size_t returned, const Page& page) {
  if (returned < static_cast<std::size_t>(page.size)) return nullptr;
  char token[32];
  std::snprintf(token, sizeof token, "n%llx", static_cast<unsigned long long>(last_id));
  return token;
}

}  // namespace granudamp::server
