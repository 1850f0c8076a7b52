// The design-map endpoints of /v1 (docs/design-curves.md "Stored maps", docs/api.md): the
// store's maps, one map's document, and a scene's link and excitation answered from a map
// by the link's closed form. No simulation runs: a prediction takes milliseconds.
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
  return {{"self", self}, {"predict", self + "/predict"}};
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

// {"scene": {...}, "set": {"link.mass_kg": 16, ...}}: the scene's link and excitation
// (after `set`, as --set) answered from the map, as `granudamp predict --db --map ID
// --format json` answers them.
void predict_from_map(const httplib::Request& req, httplib::Response& res, Context& ctx) {
  const std::int64_t id = path_id(req, 1, "map");
  json body = parse_body(req);
  if (!body.is_object()) {
    throw Problem(400, "invalid-document", "Invalid prediction request",
                  "the body must be an object {\"scene\": {...}, \"set\": {...}}",
                  {{"", "", "not an object (accepted: a JSON object)", "a JSON object"}});
  }
  for (const auto& [key, value] : body.items()) {
    if (key != "scene" && key != "set") {
      throw Problem(400, "invalid-document", "Invalid prediction request",
                    "/" + key + ": not a field of a prediction request (accepted: scene, set)",
                    {{"/" + key, "", "not a field of a prediction request (accepted: scene, set)",
                      "scene, set"}});
    }
  }
  check_inline_scene(body, "prediction");  // a file name (422), the scene schema (400)
  if (!body.contains("scene") || !body["scene"].is_object()) {
    throw Problem(400, "invalid-document", "Invalid prediction request",
                  "/scene: the scene (schemas/scene.schema.json) is required, as an object",
                  {{"/scene", "", "missing or not an object (accepted: the scene, inline)",
                    "the scene as an inline object"}});
  }
  if (body.contains("set") && !body["set"].is_object()) {
    throw Problem(400, "invalid-document", "Invalid prediction request",
                  "/set: not an object (accepted: {\"dotted.path\": value, ...}, as --set)",
                  {{"/set", "", "not an object (accepted: {\"dotted.path\": value, ...})",
                    "{\"dotted.path\": value, ...}"}});
  }
  StorePool::Lease store = ctx.stores.get();
  const results::StoredMap m = map_or_404(*store, id);
  std::vector<io::Override> overrides;
  if (body.contains("set")) {
    for (const auto& [path, value] : body["set"].items()) {
      try {
        overrides.push_back(io::make_override(path, value, path + "=" + value.dump()));
      } catch (const Error& e) {
        refuse_description(Error(e.kind(), jsonschema::child_pointer("/set", path), e.message(), ""),
                           "prediction");
      }
    }
  }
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
    const Scene scene = io::SceneDocument::of(std::move(body["scene"])).load(overrides);
    const auto* damper = std::get_if<DamperScene>(&scene);
    if (damper == nullptr) {
      throw Error(ErrorKind::refused, "/kind", "a particle scene has no link to predict",
                  "a damper scene (kind \"damper\")");
    }
    answer = sweeper::prediction_answer(*damper, map, m.engine_version);
  } catch (const Error& e) {
    refuse_description(e.within("/scene"), "prediction");
  }
  answer["map_id"] = id;
  send_json(res, 200, answer);
}

}  // namespace

std::vector<RouteHandler> map_routes() {
  return {
      {"GET", "/v1/maps", list_maps, {"page_size", "page_token"}},
      {"GET", "/v1/maps/{id}", get_map},
      {"POST", "/v1/maps/{id}/predict", predict_from_map},
  };
}

}  // namespace granudamp::server
