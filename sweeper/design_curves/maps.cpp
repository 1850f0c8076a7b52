#include "sweeper/design_curves/maps.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>
#include <set>
#include <thread>

#include "engine/error.hpp"
#include "engine/io/scene_json.hpp"
#include "engine/simulate.hpp"
#include "results/digest.hpp"

namespace granudamp::sweeper {
namespace {

using json = nlohmann::json;

json prediction_json(const LinkPrediction& p) {
  return {{"transmissibility_dB", p.transmissibility_dB},
          {"damping_effect_dB", p.damping_effect_dB},
          {"link_amplitude_m", p.link_amplitude_m},
          {"link_acceleration_m_s2", p.link_acceleration_m_s2},
          {"contact_force_amplitude_N", p.contact_force_amplitude_N},
          {"apparent_mass_kg", {{"in_phase", p.apparent_mass_kg.real()},
                                {"dissipative", -p.apparent_mass_kg.imag()}}},
          {"stable", p.stable}};
}

// The grid as identity and requests spell it; `continuation` only where it is on, so that
// a map of independent runs keeps the identity it had before continuation existed.
json grid_json(const CharacteriseGrid& grid) {
  json g = {{"frequencies_Hz", grid.frequencies_Hz},
            {"accelerations_m_s2", grid.accelerations_m_s2}};
  if (grid.continuation) g["continuation"] = true;
  if (grid.step_s > 0) g["step_s"] = grid.step_s;
  return g;
}

}  // namespace

DamperScene map_bed(const DamperScene& scene, const CharacteriseGrid& grid) {
  DamperScene bed = scene;
  bed.link.model = LinkModel::prescribed;
  if (!grid.frequencies_Hz.empty() && !grid.accelerations_m_s2.empty()) {
    bed.excitation.frequency_Hz = grid.frequencies_Hz.front();
    bed.excitation.acceleration_m_s2 = grid.accelerations_m_s2.front();
    bed.excitation.amplitude_m.reset();
  }
  return bed;
}

std::string map_identity(const json& bed, const std::string& engine_version,
                         const CharacteriseGrid& grid) {
  // json's dump of an object is sorted and compact: the bed parsed from its canonical text
  // dumps to that text again, so a map read back from a file or a store has the identity
  // it was made with.
  return results::sha256_hex(bed.dump() + "\n" + engine_version + "\n" + grid_json(grid).dump());
}

std::string map_identity(const json& document) {
  auto field = [&](const char* key, bool (json::*is_type)() const noexcept, const char* accepted) {
    const auto value = document.is_object() ? document.find(key) : document.end();
    if (!document.is_object() || value == document.end()) {
      throw Error(ErrorKind::refused, std::string("/") + key, "is missing", accepted);
    }
    if (!((*value).*is_type)()) {
      throw Error(ErrorKind::refused, std::string("/") + key,
                  std::string("is a JSON ") + value->type_name(), accepted);
    }
    return *value;
  };
  auto numbers = [&](const char* key) {
    const json list = field(key, &json::is_array, "a list of numbers");
    std::vector<double> values;
    for (std::size_t i = 0; i < list.size(); ++i) {
      if (!list[i].is_number()) {
        throw Error(ErrorKind::refused, std::string("/") + key + "/" + std::to_string(i),
                    "is not a number", "a number");
      }
      values.push_back(list[i].get<double>());
    }
    return values;
  };
  const json bed = field("bed", &json::is_object, "the canonical rig scene");
  const std::string engine = field("engine_version", &json::is_string, "an engine version");
  CharacteriseGrid grid{numbers("frequencies_Hz"), numbers("accelerations_m_s2")};
  if (document.contains("continuation")) {
    grid.continuation = field("continuation", &json::is_boolean, "true or false").get<bool>();
  }
  if (document.contains("step_s")) {
    grid.step_s = field("step_s", &json::is_number, "a time in seconds").get<double>();
  }
  return map_identity(bed, engine, grid);
}

json map_document(const Characterisation& c, const DamperScene& bed) {
  json points = json::array();
  for (const CharacterisedPoint& p : c.points) {
    points.push_back({{"frequency_Hz", p.frequency_Hz},
                      {"acceleration_m_s2", p.acceleration_m_s2},
                      {"in_phase_kg", p.mass_kg.real()},
                      {"dissipative_kg", -p.mass_kg.imag()},
                      {"uncertainty_kg", std::isfinite(p.uncertainty_kg) ? json(p.uncertainty_kg)
                                                                         : json(nullptr)},
                      {"dissipated_power_W", p.result.dissipated_power_W.value_or(0.0)},
                      {"steady_state_reached", p.result.steady_state_reached},
                      {"stop", {{"reason", p.result.stop.reason}, {"time_s", p.result.stop.time_s}}},
                      {"wall_time_s", p.result.stats.wall_time_s}});
    if (c.continuation) {
      points.back()["hysteresis_kg"] =
          std::isfinite(p.hysteresis_kg) ? json(p.hysteresis_kg) : json(nullptr);
    }
  }
  const ApparentMassMap map = c.map();
  json doc = {{"format", kMapFormat},
               {"format_version", kMapFormatVersion},
               {"engine_version", kEngineVersion},
               {"bed", json::parse(io::canonical_scene_json(bed))},
               {"granule_count", c.points.empty() ? 0 : c.points.front().result.granule_count},
               {"granule_mass_kg",
                c.points.empty() ? 0.0 : c.points.front().result.granule_mass_kg},
               {"frequencies_Hz", map.frequencies_Hz()},
               {"accelerations_m_s2", map.accelerations_m_s2()},
               {"points", points},
               {"settle", {{"steps", c.settle.steps}, {"settle_time_s", c.settle.settle_time_s},
                           {"criterion_met", c.settle.criterion_met}}},
               {"wall_time_s", c.wall_time_s}};
  if (c.continuation) doc["continuation"] = true;
  if (c.step_s > 0) doc["step_s"] = c.step_s;
  // What the map cost in simulated excitation, the ways down included (a figure that does
  // not depend on the machine's load, as wall time does).
  doc["excitation_s"] = c.excitation_s;
  return doc;
}

ApparentMassMap map_of_document(const json& doc, const std::string& origin) {
  auto refuse = [&](const std::string& pointer, const std::string& what, const std::string& accepted) {
    throw Error(ErrorKind::refused, pointer, origin + ": " + what, accepted);
  };
  // Compared as JSON values, so that a format of another type is refused, not thrown as a
  // type error.
  if (!doc.is_object() || !doc.contains("format") || doc.at("format") != kMapFormat) {
    refuse("/format", "is not a map file", std::string("a file `granudamp characterise` wrote (format ") +
                                               kMapFormat + ")");
  }
  if (!doc.contains("format_version") || doc.at("format_version") != kMapFormatVersion) {
    refuse("/format_version", "has another format version",
           "format_version " + std::to_string(kMapFormatVersion));
  }
  // Every value is read where its pointer is known, so that a wrong one is refused by name
  // (never as a JSON library's message without a place).
  auto number = [&](const json& object, const std::string& at, const char* key) {
    const auto value = object.find(key);
    if (value == object.end()) refuse(at + "/" + key, "is missing", "a number");
    if (!value->is_number()) {
      refuse(at + "/" + key, std::string("is a JSON ") + value->type_name(), "a number");
    }
    return value->get<double>();
  };
  auto numbers = [&](const char* key) {
    const std::string at = std::string("/") + key;
    const auto list = doc.find(key);
    if (list == doc.end() || !list->is_array()) refuse(at, "is not a list", "a list of numbers");
    std::vector<double> values;
    for (std::size_t i = 0; i < list->size(); ++i) {
      if (!(*list)[i].is_number())
        refuse(at + "/" + std::to_string(i), "is not a number", "a number");
      values.push_back((*list)[i].get<double>());
    }
    return values;
  };
  const std::vector<double> frequencies = numbers("frequencies_Hz");
  const std::vector<double> accelerations = numbers("accelerations_m_s2");
  const auto points = doc.find("points");
  if (points == doc.end() || !points->is_array()) {
    refuse("/points", "is not a list", "the points as `granudamp characterise` wrote them");
  }
  std::vector<std::complex<double>> mass;
  std::vector<double> uncertainty;
  for (std::size_t i = 0; i < points->size(); ++i) {
    const json& p = (*points)[i];
    const std::string at = "/points/" + std::to_string(i);
    if (!p.is_object())
      refuse(at, "is not an object", "a point as `granudamp characterise` wrote it");
    // Points are frequency major; each must sit where the grid puts it.
    const std::size_t f = i / std::max<std::size_t>(1, accelerations.size());
    const std::size_t a = i % std::max<std::size_t>(1, accelerations.size());
    if (f >= frequencies.size() || number(p, at, "frequency_Hz") != frequencies[f] ||
        number(p, at, "acceleration_m_s2") != accelerations[a]) {
      refuse(at, "is not the grid's point in frequency-major order",
             "the points as `granudamp characterise` wrote them");
    }
    mass.emplace_back(number(p, at, "in_phase_kg"), -number(p, at, "dissipative_kg"));
    const auto spread = p.find("uncertainty_kg");
    uncertainty.push_back(spread != p.end() && spread->is_null() ? 0.0
                                                                 : number(p, at, "uncertainty_kg"));
  }
  try {
    return ApparentMassMap(frequencies, accelerations, mass, uncertainty);
  } catch (const Error& e) {
    // The map's own check (a grid that is not increasing, points that do not fill it): its
    // fields, with their pointers into the map document, travel as the cause.
    throw with_cause(e, "", origin + " is refused", "");
  }
}

CharacterisedMap characterise_into(
    results::Store& store, const DamperScene& scene, const CharacteriseGrid& grid,
    const RunOptions& options,
    const std::function<void(std::size_t, std::size_t, const CharacterisedPoint&)>& on_point) {
  const DamperScene bed = map_bed(scene, grid);
  const std::string identity =
      map_identity(json::parse(io::canonical_scene_json(bed)), kEngineVersion, grid);
  if (const std::optional<results::StoredMap> stored = store.design_maps().map_with_identity(identity)) {
    return {stored->map_id, true, json::parse(stored->map_json)};
  }
  CharacterisedMap made;
  made.document = map_document(characterise_bed(bed, grid, options, on_point), bed);
  // Another process may have stored the same bed meanwhile: its map is kept and answered
  // (reused: the answer is a map stored before this one, although this call ran too).
  const results::DesignMaps::Put put =
      store.design_maps().put(identity, kEngineVersion, made.document.dump());
  made.map_id = put.map_id;
  if (!put.stored) {
    made.reused = true;
    made.document = json::parse(store.design_maps().map(put.map_id).value().map_json);
  }
  return made;
}

CharacterisedMap map_from_sweep(results::Store& store, std::int64_t sweep_id, const std::string& at) {
  const std::string which = "sweep " + std::to_string(sweep_id);
  const auto refuse = [&](const std::string& what, const std::string& accepted) {
    throw Error(ErrorKind::refused, at, which + " " + what, accepted);
  };
  const std::string rig_sweep =
      "a finished sweep with link.model \"prescribed\" whose two axes are "
      "excitation.frequency_Hz and excitation.acceleration_m_s2 (combine grid, repeats 1)";
  const std::optional<results::SweepRecord> sweep = store.queue().sweep(sweep_id);
  if (!sweep) refuse("is not in the store", rig_sweep);
  const json description = json::parse(sweep->description_json);
  CharacteriseGrid grid;
  std::set<std::string> paths;
  for (const json& axis : description.value("axes", json::array())) {
    const std::string path = axis.value("path", "");
    paths.insert(path);
    std::vector<double> values = axis.value("values", std::vector<double>{});
    std::sort(values.begin(), values.end());
    values.erase(std::unique(values.begin(), values.end()), values.end());
    if (path == "excitation.frequency_Hz") grid.frequencies_Hz = values;
    if (path == "excitation.acceleration_m_s2") grid.accelerations_m_s2 = values;
  }
  if (paths != std::set<std::string>{"excitation.frequency_Hz", "excitation.acceleration_m_s2"} ||
      description.value("combine", "grid") != "grid" || description.value("repeats", 1) != 1) {
    refuse("is not a grid of frequencies and link accelerations", rig_sweep);
  }
  const std::vector<results::JobRecord> jobs = store.queue().jobs(sweep_id);
  const std::size_t na = grid.accelerations_m_s2.size();
  std::vector<const results::JobRecord*> at_point(grid.frequencies_Hz.size() * na, nullptr);
  Characterisation c;
  std::optional<json> bed;
  int unfinished = 0;
  for (const results::JobRecord& job : jobs) {
    if (job.status != results::JobStatus::succeeded) {
      ++unfinished;
      continue;
    }
    const Scene scene = io::parse_scene(job.scene_json);
    const auto* rig = std::get_if<DamperScene>(&scene);
    if (rig == nullptr || rig->link.model != LinkModel::prescribed) {
      refuse("has job " + std::to_string(job.job_id) + ", which is not a rig run", rig_sweep);
    }
    const json this_bed = json::parse(io::canonical_scene_json(map_bed(*rig, grid)));
    if (bed && *bed != this_bed) refuse("holds more than one bed", rig_sweep);
    bed = this_bed;
    const auto f = std::find(grid.frequencies_Hz.begin(), grid.frequencies_Hz.end(),
                             rig->excitation.frequency_Hz);
    const auto a = std::find(grid.accelerations_m_s2.begin(), grid.accelerations_m_s2.end(),
                             rig->excitation.acceleration_m_s2.value_or(-1));
    if (f == grid.frequencies_Hz.end() || a == grid.accelerations_m_s2.end()) {
      refuse("has job " + std::to_string(job.job_id) + " off its own grid", rig_sweep);
    }
    at_point[static_cast<std::size_t>(f - grid.frequencies_Hz.begin()) * na +
             static_cast<std::size_t>(a - grid.accelerations_m_s2.begin())] = &job;
  }
  if (unfinished > 0) {
    refuse("has " + std::to_string(unfinished) + " of its " + std::to_string(jobs.size()) +
               " jobs not succeeded",
           "the sweep run to its end first (granudamp sweep resumes it)");
  }
  for (std::size_t i = 0; i < at_point.size(); ++i) {
    if (at_point[i] == nullptr) refuse("misses a point of its grid", rig_sweep);
    const json r = json::parse(store.results().result_json(at_point[i]->job_id).value());
    if (r.value("engine_version", "") != kEngineVersion) {
      refuse("ran on " + r.value("engine_version", std::string("another engine")),
             std::string("a sweep this engine (") + kEngineVersion + ") ran");
    }
    CharacterisedPoint p;
    p.frequency_Hz = grid.frequencies_Hz[i / na];
    p.acceleration_m_s2 = grid.accelerations_m_s2[i % na];
    p.mass_kg = std::polar(r.value("apparent_mass_kg", 0.0),
                           r.value("apparent_mass_phase_deg", 0.0) * std::numbers::pi / 180);
    p.uncertainty_kg = r.contains("apparent_mass_spread_kg") && r["apparent_mass_spread_kg"].is_number()
                           ? r["apparent_mass_spread_kg"].get<double>()
                           : std::nan("");
    p.result.dissipated_power_W = r.value("dissipated_power_W", 0.0);
    p.result.steady_state_reached = r.value(json::json_pointer("/steady_state/reached"), false);
    p.result.stop.reason = r.value(json::json_pointer("/stop/reason"), std::string("duration"));
    p.result.stop.time_s = r.value(json::json_pointer("/stop/time_s"), 0.0);
    p.result.stats.wall_time_s = r.value("wall_time_s", 0.0);
    p.result.granule_count = r.value("granule_count", 0);
    p.result.granule_mass_kg = r.value("granule_mass_kg", 0.0);
    if (i == 0) {
      c.settle.steps = r.value(json::json_pointer("/settle/steps"), 0L);
      c.settle.settle_time_s = r.value(json::json_pointer("/settle/settle_time_s"), 0.0);
      c.settle.criterion_met = r.value(json::json_pointer("/settle/criterion_met"), false);
    }
    c.wall_time_s += p.result.stats.wall_time_s;
    c.excitation_s += p.result.stop.time_s;
    c.points.push_back(std::move(p));
  }
  const Scene bed_scene = io::parse_scene(bed->dump());
  CharacterisedMap made;
  made.document = map_document(c, std::get<DamperScene>(bed_scene));
  const results::DesignMaps::Put put = store.design_maps().put(
      map_identity(*bed, kEngineVersion, grid), kEngineVersion, made.document.dump());
  made.map_id = put.map_id;
  if (!put.stored) {
    made.reused = true;
    made.document = json::parse(store.design_maps().map(put.map_id).value().map_json);
  }
  return made;
}

MapAsked ask_for_map(results::Store& store, const DamperScene& scene, const CharacteriseGrid& grid) {
  // The map's own check of a grid, so that a request is refused as a map would be.
  const std::size_t n = grid.frequencies_Hz.size() * grid.accelerations_m_s2.size();
  ApparentMassMap(grid.frequencies_Hz, grid.accelerations_m_s2,
                  std::vector<std::complex<double>>(n), std::vector<double>(n));
  const DamperScene bed = map_bed(scene, grid);
  const std::string bed_json = io::canonical_scene_json(bed);
  const std::string identity = map_identity(json::parse(bed_json), kEngineVersion, grid);
  MapAsked asked;
  if (const auto stored = store.design_maps().map_with_identity(identity)) {
    asked.map_id = stored->map_id;
    return asked;
  }
  const results::DesignMaps::Queued q =
      store.design_maps().queue_request(identity, bed_json, grid_json(grid).dump());
  asked.request_id = q.request_id;
  asked.queued = q.queued;
  return asked;
}

void run_map_requests(const std::string& db_path, const std::atomic<bool>& stop, int threads) {
  results::Store store(db_path);
  store.design_maps().requeue_requests();
  while (!stop.load()) {
    const std::optional<results::MapRequest> request = store.design_maps().claim_request();
    if (!request) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    try {
      const json grid_doc = json::parse(request->grid_json);
      const CharacteriseGrid grid{grid_doc.at("frequencies_Hz").get<std::vector<double>>(),
                                  grid_doc.at("accelerations_m_s2").get<std::vector<double>>(),
                                  grid_doc.value("continuation", false),
                                  grid_doc.value("step_s", 0.0)};
      const DamperScene bed = std::get<DamperScene>(io::parse_scene(request->bed_json));
      RunOptions options;
      options.threads = threads;
      options.cancel = &stop;
      const CharacterisedMap made = characterise_into(store, bed, grid, options);
      store.design_maps().finish_request(request->request_id, made.map_id);
    } catch (const Cancelled&) {
      store.design_maps().requeue_requests();  // this server's one running request
    } catch (const results::StoreError&) {
      throw;  // the store's fault: the server starts this loop over, the request requeued
    } catch (const std::exception& e) {
      store.design_maps().fail_request(request->request_id, e.what());
    }
  }
}

json prediction_answer(const DamperScene& scene, const ApparentMassMap& map,
                       const std::string& map_engine_version) {
  return prediction_answer(scene, predict_link(scene.link, scene.excitation, map),
                           map_engine_version);
}

json prediction_answer(const DamperScene& scene, const std::vector<LinkPrediction>& branches,
                       const std::string& map_engine_version) {
  json out = prediction_json(branches.front());
  out["branches"] = json::array();
  for (const LinkPrediction& p : branches) out["branches"].push_back(prediction_json(p));
  out["bare_transmissibility_dB"] = bare_transmissibility_dB(scene.link, scene.excitation.frequency_Hz);
  out["frequency_Hz"] = scene.excitation.frequency_Hz;
  out["source"] = "design-curve";
  out["map_engine_version"] = map_engine_version;
  return out;
}

}  // namespace granudamp::sweeper
