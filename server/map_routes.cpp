// The design-map endpoints of /v1 (docs/design-curves.md "Stored maps", docs/api.md): a
// bed's map asked for (answered from the store, or queued for the server's characteriser:
// sweeper::run_map_requests), the store's maps, one map's document, and a scene's link and
// excitation answered from a map by the link's closed form (milliseconds, no simulation).
#include <algorithm>
#include <string>
#include <vector>

// Before httplib.h: <resolv.h>, which it includes, defines a macro _res that breaks
// Eigen (a parameter of that name), which the engine headers include.
#include "sweeper/design_curves/maps.hpp"
#include "engine/error.hpp"
#include "engine/io/scene_json.hpp"
#include "jsonschema/pointer.hpp"
#include "server/http_support.hpp"
#include "server/route_tables.hpp"
#include "sweeper/design_curves/fast_path.hpp"

namespace granudamp::server {
namespace {

results::StoredMap map_or_404(results::Store& store, std::int64_t id) {
  std::optional<results::StoredMap> map = store.design_maps().map(id);
  if (!map) {
    throw Problem(404, "not-found", "No such map",
                  "there is no design map " + std::to_string(id) +
                      " (accepted: the id of a map in GET /v1/maps)");
  }
  return *map;
}

json links_of(std::int64_t id) {
  const std::string self = "/v1/maps/" + std::to_string(id);
  return {{"self", self}, {"predict", self + "/predict"}, {"validation", self + "/validation"}};
}

// A listing's entry: what identifies the map and its grid, without the points.
json map_summary(const results::StoredMap& m) {
  const json doc = json::parse(m.map_json);
  return {{"id", m.map_id},
          {"identity", m.identity},
          {"engine_version", m.engine_version},
          {"created_unix_s", m.created_unix_s},
          {"granule_count", doc.value("granule_count", json(nullptr))},
          {"granule_mass_kg", doc.value("granule_mass_kg", json(nullptr))},
          {"frequencies_Hz", doc.value("frequencies_Hz", json::array())},
          {"accelerations_m_s2", doc.value("accelerations_m_s2", json::array())},
          {"points", doc.contains("points") ? doc["points"].size() : 0},
          {"wall_time_s", doc.value("wall_time_s", json(nullptr))},
          {"links", links_of(m.map_id)}};
}

void list_maps(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  const Page page = page_of(req);
  StorePool::Lease store = ctx.stores.get();
  const std::vector<results::StoredMap> maps = store->design_maps().maps_after(page.after_id, page.size);
  json items = json::array();
  for (const results::StoredMap& m : maps) items.push_back(map_summary(m));
  send_json(res, 200,
            {{"maps", items},
             {"next_page_token",
              next_page_token(maps.empty() ? 0 : maps.back().map_id, maps.size(), page)}});
}

// The map document as `granudamp characterise` wrote it (a client may save it as a map
// file), with the store's id, identity, time and links beside its own fields.
void get_map(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  StorePool::Lease store = ctx.stores.get();
  const results::StoredMap m = map_or_404(*store, path_id(req, 1, "map"));
  json doc = json::parse(m.map_json);
  doc["map_id"] = m.map_id;
  doc["identity"] = m.identity;
  doc["created_unix_s"] = m.created_unix_s;
  doc["links"] = links_of(m.map_id);
  send_json(res, 200, doc);
}

// The map measured against the coupled runs of its bed in the store, as `granudamp
// validate-map --db --map ID` prints it (docs/design-curves.md "The fast path").
void get_map_validation(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  StorePool::Lease store = ctx.stores.get();
  const results::StoredMap m = map_or_404(*store, path_id(req, 1, "map"));
  json out = sweeper::validation_json(sweeper::design_curve_source(*store, m.map_id).validation);
  out["map_id"] = m.map_id;
  send_json(res, 200, out);
}

// A request body {"scene": {...}, "set": {...}, and the `more` fields}, checked: an object
// of those fields only, the scene inline and following its schema, `set` an object. Each
// refusal a 400 (422 for a scene given as a file name) naming the field; `what` names the
// request in them ("prediction").
void check_scene_body(const json& body, const std::vector<std::string>& more,
                      const std::string& what) {
  std::vector<std::string> fields = {"scene", "set"};
  fields.insert(fields.end(), more.begin(), more.end());
  const std::string accepted = join_words(fields, ", ");
  const std::string title = "Invalid " + what + " request";
  if (!body.is_object()) {
    throw Problem(400, "invalid-document", title, "the body must be an object of " + accepted,
                  {{"", "", "not an object (accepted: a JSON object)", "a JSON object"}});
  }
  for (const auto& [key, value] : body.items()) {
    if (std::find(fields.begin(), fields.end(), key) == fields.end()) {
      const std::string pointer = jsonschema::child_pointer("", key);
      throw Problem(400, "invalid-document", title,
                    pointer + ": not a field of a " + what + " request (accepted: " + accepted + ")",
                    {{pointer, "", "not a field of a " + what + " request (accepted: " + accepted + ")",
                      accepted}});
    }
  }
  check_inline_scene(body, what);  // a file name (422), the scene schema (400)
  if (!body.contains("scene") || !body["scene"].is_object()) {
    throw Problem(400, "invalid-document", title,
                  "/scene: the scene (schemas/scene.schema.json) is required, as an object",
                  {{"/scene", "", "missing or not an object (accepted: the scene, inline)",
                    "the scene as an inline object"}});
  }
  if (body.contains("set") && !body["set"].is_object()) {
    throw Problem(400, "invalid-document", title,
                  "/set: not an object (accepted: {\"dotted.path\": value, ...}, as --set)",
                  {{"/set", "", "not an object (accepted: {\"dotted.path\": value, ...})",
                    "{\"dotted.path\": value, ...}"}});
  }
}

// The damper scene of a checked body, `set` applied in order as --set; each refusal as a
// problem naming its field (/set/PATH, /scene/...).
DamperScene damper_of_body(json& body, const std::string& what) {
  std::vector<io::Override> overrides;
  if (body.contains("set")) {
    for (const auto& [path, value] : body["set"].items()) {
      try {
        overrides.push_back(io::make_override(path, value, path + "=" + value.dump()));
      } catch (const Error& e) {
        refuse_description(Error(e.kind(), jsonschema::child_pointer("/set", path), e.message(), ""),
                           what);
      }
    }
  }
  try {
    Scene scene = io::SceneDocument::of(std::move(body["scene"])).load(overrides);
    auto* damper = std::get_if<DamperScene>(&scene);
    if (damper == nullptr) {
      throw Error(ErrorKind::refused, "/kind", "a particle scene has no bed or link",
                  "a damper scene (kind \"damper\")");
    }
    return std::move(*damper);
  } catch (const Error& e) {
    refuse_description(e.within("/scene"), what);
  }
}

// {"scene": {...}, "set": {"link.mass_kg": 16, ...}}: the scene's link and excitation
// (after `set`, as --set) answered from the map, as `granudamp predict --db --map ID
// --format json` answers them.
void predict_from_map(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  const std::int64_t id = path_id(req, 1, "map");
  json body = parse_body(req);
  check_scene_body(body, {}, "prediction");
  StorePool::Lease store = ctx.stores.get();
  const results::StoredMap m = map_or_404(*store, id);
  const DamperScene scene = damper_of_body(body, "prediction");
  // A stored map that cannot be read is the store's fault, not the request's: a 500.
  const ApparentMassMap map = [&] {
    try {
      return sweeper::map_of_document(json::parse(m.map_json), "map " + std::to_string(id));
    } catch (const Error& e) {
      throw std::runtime_error(std::string("stored design map is unusable: ") + e.what());
    }
  }();
  json answer;
  try {
    answer = sweeper::prediction_answer(scene, map, m.engine_version);
  } catch (const Error& e) {
    refuse_description(e.within("/scene"), "prediction");
  }
  answer["map_id"] = id;
  send_json(res, 200, answer);
}

json request_json(const results::MapRequest& r) {
  const std::string self = "/v1/map-requests/" + std::to_string(r.request_id);
  json links = {{"self", self}};
  if (r.map_id > 0) links["map"] = "/v1/maps/" + std::to_string(r.map_id);
  auto time_or_null = [](double t) { return t > 0 ? json(t) : json(nullptr); };
  return {{"id", r.request_id},
          {"identity", r.identity},
          {"status", r.status},
          {"map_id", r.map_id > 0 ? json(r.map_id) : json(nullptr)},
          {"error", r.error.empty() ? json(nullptr) : json(r.error)},
          {"grid", json::parse(r.grid_json)},
          {"created_unix_s", r.created_unix_s},
          {"started_unix_s", time_or_null(r.started_unix_s)},
          {"finished_unix_s", time_or_null(r.finished_unix_s)},
          {"links", links}};
}

// {"scene", "set", "frequencies_Hz", "accelerations_m_s2", "continuation", "step_s"}: the map
// of the scene's bed on that grid (continuation optional, false by default; step_s with
// it). Stored already (this bed, grid and engine): 200 with it, reused. Else the
// characterisation is queued for the server's characteriser (one at a time, minutes of
// DEM): 202 with the request to follow (Location: /v1/map-requests/{id}); the same asked
// again while it waits or runs is that request.
void post_map(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  json body = parse_body(req);
  check_scene_body(body, {"frequencies_Hz", "accelerations_m_s2", "continuation", "step_s"},
                   "characterisation");
  CharacteriseGrid grid;
  for (auto [key, axis] : {std::pair{"frequencies_Hz", &grid.frequencies_Hz},
                           std::pair{"accelerations_m_s2", &grid.accelerations_m_s2}}) {
    const std::string pointer = std::string("/") + key;
    const auto list = body.find(key);
    if (list == body.end() || !list->is_array()) {
      throw Problem(400, "invalid-document", "Invalid characterisation request",
                    pointer + ": missing or not a list (accepted: numbers > 0 in increasing order)",
                    {{pointer, "", "missing or not a list (accepted: numbers > 0 in increasing order)",
                      "numbers > 0 in increasing order"}});
    }
    for (std::size_t i = 0; i < list->size(); ++i) {
      if (!(*list)[i].is_number()) {
        const std::string at = jsonschema::child_pointer(pointer, i);
        throw Problem(400, "invalid-document", "Invalid characterisation request",
                      at + ": not a number (accepted: a number > 0)",
                      {{at, "", "not a number (accepted: a number > 0)", "a number > 0"}});
      }
      axis->push_back((*list)[i].get<double>());
    }
  }
  if (const auto continuation = body.find("continuation"); continuation != body.end()) {
    if (!continuation->is_boolean()) {
      throw Problem(400, "invalid-document", "Invalid characterisation request",
                    "/continuation: not true or false (accepted: a boolean)",
                    {{"/continuation", "", "not true or false (accepted: a boolean)", "a boolean"}});
    }
    grid.continuation = continuation->get<bool>();
  }
  if (const auto step = body.find("step_s"); step != body.end()) {
    if (!step->is_number() || !(step->get<double>() > 0)) {
      throw Problem(400, "invalid-document", "Invalid characterisation request",
                    "/step_s: not a number > 0 (accepted: seconds, with continuation)",
                    {{"/step_s", "", "not a number > 0 (accepted: seconds, with continuation)",
                      "a number > 0"}});
    }
    grid.step_s = step->get<double>();
    if (!grid.continuation) {
      throw Problem(422, "cannot-run", "The characterisation cannot run",
                    "/step_s: given without continuation (independent points each last the "
                    "scene's numerics.duration_s)",
                    {{"/step_s", "", "given without continuation", "\"continuation\": true beside it"}});
    }
  }
  const long long points = static_cast<long long>(grid.frequencies_Hz.size()) *
                           static_cast<long long>(grid.accelerations_m_s2.size());
  if (points > ctx.settings.max_jobs_per_request) {
    refuse_description(Error(ErrorKind::too_many_jobs, "/frequencies_Hz",
                             "the grid is " + std::to_string(points) +
                                 " points, each a DEM run, more than this server queues for one "
                                 "request, " + std::to_string(ctx.settings.max_jobs_per_request),
                             "fewer frequencies or accelerations"),
                       "characterisation");
  }
  const DamperScene scene = damper_of_body(body, "characterisation");
  StorePool::Lease store = ctx.stores.get();
  sweeper::MapAsked asked;
  try {
    asked = sweeper::ask_for_map(*store, scene, grid);
  } catch (const Error& e) {
    refuse_description(e, "characterisation");  // the grid, checked as a map's
  }
  if (asked.map_id > 0) {
    res.set_header("Location", "/v1/maps/" + std::to_string(asked.map_id));
    json answer = map_summary(store->design_maps().map(asked.map_id).value());
    answer["reused"] = true;
    send_json(res, 200, answer);
    return;
  }
  res.set_header("Location", "/v1/map-requests/" + std::to_string(asked.request_id));
  send_json(res, 202, request_json(store->design_maps().request(asked.request_id).value()));
}

void get_map_request(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  const std::int64_t id = path_id(req, 1, "map request");
  StorePool::Lease store = ctx.stores.get();
  const std::optional<results::MapRequest> r = store->design_maps().request(id);
  if (!r) {
    throw Problem(404, "not-found", "No such map request",
                  "there is no map request " + std::to_string(id));
  }
  send_json(res, 200, request_json(*r));
}

// The map a finished sweep of rig runs measured, stored under its identity, as `granudamp
// map-from-sweep --db --sweep ID` makes it (docs/design-curves.md "Characterising as a
// sweep"): 201 with the stored map, or 200 with the map the store had for that bed on that
// grid (reused). No DEM runs: the sweep's jobs are its points. 404 for an unknown sweep;
// 422 naming what is wrong for one that is not a finished grid of rig runs.
void post_sweep_map(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  const std::int64_t id = path_id(req, 1, "sweep");
  StorePool::Lease store = ctx.stores.get();
  if (!store->queue().sweep(id)) {
    throw Problem(404, "not-found", "No such sweep", "there is no sweep " + std::to_string(id));
  }
  sweeper::CharacterisedMap made;
  try {
    made = sweeper::map_from_sweep(*store, id, "/sweep");
  } catch (const Error& e) {
    refuse_description(e, "map of the sweep");
  }
  res.set_header("Location", "/v1/maps/" + std::to_string(made.map_id));
  json answer = map_summary(store->design_maps().map(made.map_id).value());
  answer["reused"] = made.reused;
  send_json(res, made.reused ? 200 : 201, answer);
}

}  // namespace

std::vector<RouteHandler> map_routes() {
  return {
      {"POST", "/v1/maps", post_map},
      {"GET", "/v1/maps", list_maps, {"page_size", "page_token"}},
      {"GET", "/v1/maps/{id}", get_map},
      {"POST", "/v1/maps/{id}/predict", predict_from_map},
      {"GET", "/v1/maps/{id}/validation", get_map_validation},
      {"GET", "/v1/map-requests/{id}", get_map_request},
      {"POST", "/v1/sweeps/{id}/map", post_sweep_map},
  };
}

}  // namespace granudamp::server
