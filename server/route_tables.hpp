#pragma once
// The route groups of the API and the checks their handlers share (internal to server/).
#include <string>
#include <vector>

#include "engine/error.hpp"
#include "server/http_support.hpp"

namespace granudamp::server {

// Checks `doc` against schemas/<name>.schema.json: a 400 Problem listing every violation,
// their pointers prefixed by `at` (where `doc` sits in the request body).
void validate_against(const std::string& name, const json& doc, const std::string& at,
                      const std::string& what);
// A description the sweeper refused, as the Problem its kind calls for: 400 for malformed
// or schema-invalid documents, 413 for too many jobs, 422 for the rest.
[[noreturn]] void refuse_description(const Error& e, const std::string& what);

// The server reads no file a client names. check_inline_scene: a description's "scene"
// must be inline (422) and follow scene.schema.json (400; the violations' pointers under
// `scene_at`, where the scene sits in the client's body). refuse_packing_file: an Error
// at /scene/granules/packing_file if a scene's granules come from one.
void check_inline_scene(const json& doc, const std::string& what,
                        const std::string& scene_at = "/scene");
void refuse_packing_file(const std::string& packing_file);

// The sweep `id`, or a 404 Problem naming it.
results::SweepRecord sweep_or_404(results::Store& store, std::int64_t id);
// GET /v1/sweeps/{id}/columns: the sweep's jobs and results column by column
// (sweep_columns_route.cpp).
void get_sweep_columns(const httplib::Request& req, httplib::Response& res, Context& ctx);

// The routes of sweeps, runs, jobs, results and the service (routes.cpp).
std::vector<RouteHandler> sweep_routes();
// The routes of design optimisations (optimisation_routes.cpp).
std::vector<RouteHandler> optimisation_routes();
// The routes of design maps (map_routes.cpp).
std::vector<RouteHandler> map_routes();

}  // namespace granudamp::server
