// Serves the embedded dashboard files (server/dashboard/, compiled in by
// server/embed_files.cmake) with headers that keep the page to its own origin.
#include "server/dashboard.hpp"

#include <httplib.h>

#include <algorithm>
#include <string_view>

#include "server/embedded_files.hpp"

namespace granudamp::server {
namespace {

constexpr std::string_view kPrefix = "/dashboard/";

std::string content_type(std::string_view path) {
  const auto ends_with = [&](std::string_view suffix) {
    return path.size() >= suffix.size() && path.substr(path.size() - suffix.size()) == suffix;
  };
  if (ends_with(".html")) return "text/html; charset=utf-8";
  if (ends_with(".js")) return "text/javascript; charset=utf-8";
  if (ends_with(".css")) return "text/css; charset=utf-8";
  if (ends_with(".svg")) return "image/svg+xml";
  return "text/plain; charset=utf-8";  // the licence files
}

const EmbeddedFile* find_file(std::string_view name) {
  const std::vector<EmbeddedFile>& files = dashboard_files();
  const auto at =
      std::lower_bound(files.begin(), files.end(), name,
                       [](const EmbeddedFile& f, std::string_view n) { return f.path < n; });
  return at != files.end() && at->path == name ? &*at : nullptr;
}

// The file a dashboard path names ("/dashboard/" is index.html), or null.
const EmbeddedFile* file_for(const std::string& path) {
  if (path.compare(0, kPrefix.size(), kPrefix) != 0) return nullptr;
  const std::string_view name = std::string_view(path).substr(kPrefix.size());
  return find_file(name.empty() ? "index.html" : name);
}

void serve_file(const EmbeddedFile& file, httplib::Response& res) {
  res.status = 200;
  res.set_content(std::string(file.text()), content_type(file.path));
  // Nothing is loaded from another origin, no inline script runs and no other site may
  // frame the page. Inline styles are allowed: the charting library positions with them.
  res.set_header("Content-Security-Policy",
                 "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
                 "img-src 'self' data: blob:; connect-src 'self'; frame-ancestors 'none'; "
                 "base-uri 'none'; form-action 'none'");
  res.set_header("X-Content-Type-Options", "nosniff");
  res.set_header("Referrer-Policy", "no-referrer");
  // A new binary may bring a new page: the browser asks again each time (cheap on loopback).
  res.set_header("Cache-Control", "no-cache");
}

}  // namespace

bool is_dashboard_path(const std::string& path) {
  return path == "/" || path == "/dashboard" || file_for(path) != nullptr;
}

void register_dashboard(httplib::Server& http) {
  const auto redirect = [](const httplib::Request&, httplib::Response& res) {
    res.set_redirect("/dashboard/", 302);
  };
  http.Get("/", redirect);
  http.Get("/dashboard", redirect);
  http.Get("/dashboard/.*", [](const httplib::Request& req, httplib::Response& res) {
    const EmbeddedFile* file = file_for(req.path);
    // Unhandled: the server's error handler answers 404 as a problem document.
    if (file == nullptr) {
      res.status = 404;
      return;
    }
    serve_file(*file, res);
  });
}

}  // namespace granudamp::server
