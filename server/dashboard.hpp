#pragma once
// The web dashboard of granudamp serve (docs/dashboard.md): static pages compiled into the
// binary and served beside /v1 on the same port. The pages are a client of /v1 and hold
// no data of their own.
#include <string>

namespace httplib {
class Server;
}

namespace granudamp::server {

// Serves GET / (a redirect to /dashboard/), GET /dashboard/ (the page) and
// GET /dashboard/FILE (its scripts, styles and the charting library).
void register_dashboard(httplib::Server& http);

// Whether a GET of `path` is one of the dashboard's files. They need no token: they carry
// no data, and the page must load before it can ask for the token.
bool is_dashboard_path(const std::string& path);

}  // namespace granudamp::server
