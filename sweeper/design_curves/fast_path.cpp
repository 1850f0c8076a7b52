#include "sweeper/design_curves/fast_path.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <string>
#include <variant>

#include "engine/error.hpp"
#include "engine/io/scene_json.hpp"
#include "results/digest.hpp"
#include "sweeper/design_curves/maps.hpp"
#include "sweeper/scheduling/job_runner.hpp"

namespace granudamp::sweeper {
namespace {

using nlohmann::json;

std::string map_words(std::int64_t map_id) { return "design map " + std::to_string(map_id); }

// The first pointer at which two JSON documents differ (RFC 6902's diff, its first
// operation): "" when they are equal.
std::string first_difference(const json& a, const json& b) {
  const json patch = json::diff(a, b);
  return patch.empty() ? "" : patch.front().value("path", "");
}

// The value at `pointer` of `doc` as a message shows it ("absent" where there is none).
std::string value_at(const json& doc, const std::string& pointer) {
  const json::json_pointer p(pointer);
  return doc.contains(p) ? echoed(doc.at(p).dump()) : std::string("absent");
}

double number_or(const json& doc, const char* key, double fallback) {
  const auto it = doc.find(key);
  return it != doc.end() && it->is_number() ? it->get<double>() : fallback;
}

// The first-order error bar the map's own uncertainty gives the damping effect at a branch:
// the largest change of D when the branch's apparent mass moves by the map's uncertainty
// there, in phase or dissipative, either way (the fixed point held where it is: the
// amplitude's own shift is of second order).
double map_term_dB(const DamperScene& scene, const ApparentMassMap& map, const LinkPrediction& p) {
  const double f = scene.excitation.frequency_Hz;
  const double u = map.uncertainty_kg(f, p.link_acceleration_m_s2);
  const double at = std::abs(link_response(scene.link, f, p.apparent_mass_kg));
  double largest = 0;
  for (const std::complex<double> d : {std::complex<double>(u, 0), std::complex<double>(-u, 0),
                                       std::complex<double>(0, u), std::complex<double>(0, -u)}) {
    const double moved = std::abs(link_response(scene.link, f, p.apparent_mass_kg + d));
    largest = std::max(largest, std::abs(20 * std::log10(moved / at)));
  }
  return largest;
}

std::string link_model_of(const Scene& scene) {
  return io::scene_to_json(scene).at("link").at("model").get<std::string>();
}

double base_acceleration_m_s2(const ExcitationSpec& e) {
  const double w = e.angular_frequency_rad_s();
  return e.displacement_amplitude_m() * w * w;
}

// bed_key's JSON.
json bed_json(const DamperScene& scene) {
  DamperScene bed = settle_inputs(scene);
  bed.numerics = Numerics{};
  return json::parse(io::canonical_scene_json(bed));
}

}  // namespace

std::string bed_key(const Scene& scene) {
  const auto* damper = std::get_if<DamperScene>(&scene);
  return damper == nullptr ? "" : bed_json(*damper).dump();
}

MapValidation validate_map(results::Store& store, const ApparentMassMap& map, const json& document) {
  MapValidation v;
  v.map_wall_time_s = number_or(document, "wall_time_s", 0);
  const Scene bed = io::parse_scene(document.at("bed").dump());
  const std::string key = bed_key(bed);
  const json granules = json::parse(io::canonical_scene_json(bed)).at("granules");
  double sum_sq = 0;
  for (const results::JobResults::BedRun& run :
       store.results().runs_where_scene("$.granules", granules.dump())) {
    const Scene scene = io::parse_scene(run.scene_json);
    const auto* damper = std::get_if<DamperScene>(&scene);
    if (damper == nullptr || damper->link.model == LinkModel::prescribed) continue;
    if (bed_key(scene) != key) continue;  // the granules alike, the bore or walls not
    // A DEM run: a design-curve answer has no settle key, so runs_where_scene has none.
    const json result = json::parse(run.result_json);
    ValidationPoint point;
    point.job_id = run.job_id;
    point.link_model = result.value("model", "");
    point.link_mass_kg = damper->link.mass_kg;
    point.frequency_Hz = damper->excitation.frequency_Hz;
    point.acceleration_m_s2 = base_acceleration_m_s2(damper->excitation);
    point.coupled_damping_effect_dB = number_or(result, "damping_effect_dB", 0);
    point.coupled_link_amplitude_m = number_or(result, "link_amplitude_m", 0);
    point.coupled_wall_time_s = run.wall_time_s;
    point.engine_version = result.value("engine_version", "");
    try {
      const std::vector<LinkPrediction> branches = predict_link(damper->link, damper->excitation, map);
      // The branch the run rang up to: the one nearest its link amplitude.
      const auto nearest = std::min_element(
          branches.begin(), branches.end(), [&](const LinkPrediction& a, const LinkPrediction& b) {
            return std::abs(std::log(a.link_amplitude_m / point.coupled_link_amplitude_m)) <
                   std::abs(std::log(b.link_amplitude_m / point.coupled_link_amplitude_m));
          });
      point.branches = static_cast<int>(branches.size());
      point.predicted_damping_effect_dB = nearest->damping_effect_dB;
      point.predicted_link_amplitude_m = nearest->link_amplitude_m;
      point.error_dB = nearest->damping_effect_dB - point.coupled_damping_effect_dB;
      ++v.compared;
      sum_sq += *point.error_dB * *point.error_dB;
      v.max_abs_error_dB = std::max(v.max_abs_error_dB.value_or(0), std::abs(*point.error_dB));
      v.coupled_wall_time_s += run.wall_time_s;
    } catch (const Error& refused) {
      point.refused = refused.what();
    }
    v.points.push_back(std::move(point));
  }
  if (v.compared > 0) v.rms_error_dB = std::sqrt(sum_sq / v.compared);
  return v;
}

json validation_json(const MapValidation& v) {
  const auto optional = [](const std::optional<double>& x) { return x ? json(*x) : json(nullptr); };
  json points = json::array();
  for (const ValidationPoint& p : v.points) {
    json point = {{"job_id", p.job_id},
                  {"link_model", p.link_model},
                  {"link_mass_kg", p.link_mass_kg},
                  {"frequency_Hz", p.frequency_Hz},
                  {"acceleration_m_s2", p.acceleration_m_s2},
                  {"coupled_damping_effect_dB", p.coupled_damping_effect_dB},
                  {"coupled_link_amplitude_m", p.coupled_link_amplitude_m},
                  {"coupled_wall_time_s", p.coupled_wall_time_s},
                  {"engine_version", p.engine_version},
                  {"predicted_damping_effect_dB", optional(p.predicted_damping_effect_dB)},
                  {"predicted_link_amplitude_m", optional(p.predicted_link_amplitude_m)},
                  {"error_dB", optional(p.error_dB)},
                  {"branches", p.branches}};
    if (!p.refused.empty()) point["refused"] = p.refused;
    points.push_back(std::move(point));
  }
  return {{"runs", v.points.size()},
          {"compared", v.compared},
          {"max_abs_error_dB", optional(v.max_abs_error_dB)},
          {"rms_error_dB", optional(v.rms_error_dB)},
          {"coupled_wall_time_s", v.coupled_wall_time_s},
          {"map_wall_time_s", v.map_wall_time_s},
          {"points", points}};
}

DesignCurveSource design_curve_source(results::Store& store, std::int64_t map_id,
                                      const std::string& at) {
  const std::optional<results::StoredMap> stored = store.design_maps().map(map_id);
  if (!stored) {
    throw Error(ErrorKind::refused, at, "names no map of this store: there is no " + map_words(map_id),
                "the map_id of a stored map (granudamp characterise --db; GET /v1/maps)");
  }
  const json document = json::parse(stored->map_json);
  DesignCurveSource source{.map_id = map_id,
                           .identity = stored->identity,
                           .engine_version = stored->engine_version,
                           .bed_key = "",
                           .bed = document.at("bed"),
                           .map = map_of_document(document, map_words(map_id)),
                           .validation = {}};
  source.bed_key = bed_key(io::parse_scene(source.bed.dump()));
  source.validation = validate_map(store, source.map, document);
  return source;
}

json design_curve_result(const DamperScene& scene, const DesignCurveSource& source) {
  const std::vector<LinkPrediction> branches = predict_link(scene.link, scene.excitation, source.map);
  json out = prediction_answer(scene, branches, source.engine_version);
  out["map_id"] = source.map_id;
  out["map_identity"] = source.identity;
  out["model"] = link_model_of(Scene(scene));
  // The error bar: the map's own uncertainty carried through the closed form, and the map's
  // measured error against the coupled runs of its bed (their RMS; it holds those runs' own
  // seed scatter too, so it errs on the large side), combined in quadrature.
  const double map_dB = map_term_dB(scene, source.map, branches.front());
  const MapValidation& v = source.validation;
  const double validation_dB = v.rms_error_dB.value_or(0);
  const double u = std::hypot(map_dB, validation_dB);
  out["damping_effect_uncertainty_dB"] = u;
  out["transmissibility_uncertainty_dB"] = u;
  out["uncertainty"] = {{"map_dB", map_dB},
                        {"validation_dB", v.rms_error_dB ? json(*v.rms_error_dB) : json(nullptr)},
                        {"validation_runs", v.compared}};
  out["validation"] = {
      {"compared", v.compared},
      {"max_abs_error_dB", v.max_abs_error_dB ? json(*v.max_abs_error_dB) : json(nullptr)},
      {"rms_error_dB", v.rms_error_dB ? json(*v.rms_error_dB) : json(nullptr)}};
  // First, on every answer: what it is, where a table shows only its warnings (the results
  // table, its CSV), so that nobody mistakes it for a DEM run.
  json warnings = json::array({"design-curve: answered from " + map_words(source.map_id) +
                               " by the link's closed form, not a DEM run"});
  if (v.compared == 0) {
    warnings.push_back(map_words(source.map_id) +
                       " has not been measured against any coupled run of its bed in this store: "
                       "the error bar holds the map's own uncertainty only");
  }
  if (branches.size() > 1) {
    warnings.push_back("the link has " + std::to_string(branches.size()) +
                       " branches here (a jump); this answer is the first, `branches` lists all");
  }
  out["warnings"] = warnings;
  return out;
}

void answer_from_map(const Sweep& sweep, std::vector<Job>& jobs, const DesignCurveSource& source) {
  const json map_bed_inputs = json::parse(source.bed_key);
  const std::string validation_key = validation_json(source.validation).dump();
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    Job& job = jobs[j];
    const auto* damper = std::get_if<DamperScene>(&job.scene);
    if (damper == nullptr) {
      throw Error(ErrorKind::refused, "/scene", "is a particle scene, and a design map answers a damper's link",
                  "a damper scene with the map's bed");
    }
    if (bed_key(job.scene) != source.bed_key) {
      const json mine = bed_json(*damper);
      const std::string differs = first_difference(map_bed_inputs, mine);
      throw Error(ErrorKind::refused, "/design_map",
                  map_words(source.map_id) + " is of another bed" +
                      (differs.empty() ? std::string()
                                       : ": " + dotted_path(differs) + " is " +
                                             value_at(map_bed_inputs, differs) + " there and " +
                                             value_at(mine, differs) + " in this sweep's scene"),
                  "a map of this scene's bed (granudamp characterise SCENE --db), or the map's "
                  "bed as the scene");
    }
    const auto started = std::chrono::steady_clock::now();
    json result;
    try {
      result = design_curve_result(*damper, source);
    } catch (const Error& refused) {
      throw blamed_on_sweep(sweep, jobs, j, refused,
                            "is outside " + map_words(source.map_id) + "; nothing was queued");
    }
    results::JobOutput output;
    output.result_json = result.dump();
    output.scalars = result_scalars(result);
    output.wall_time_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    results::NewJob& record = job.record;
    // The answer is the scene's, the map's and, through its error bar, the validation's
    // as it stands: a coupled run stored since makes another answer, not a reused one.
    record.identity = results::sha256_hex(record.scene_json + "\n" + kEngineVersion +
                                          "\ndesign-curve " + source.identity + "\n" +
                                          validation_key);
    record.settle_key.clear();
    record.predicted_cpu_s = 0;
    record.answered = std::move(output);
  }
}

std::vector<DesignMapOffer> design_map_offers(results::Store& store, const Sweep& sweep) {
  std::vector<DesignMapOffer> offers;
  for (const Axis& axis : sweep.axes) {
    if (!is_design_curve_field(axis.pointer)) return offers;
  }
  Sweep plain = sweep;
  plain.design_map = 0;
  plain.design_map_auto = false;
  const std::vector<Job> jobs = expand(plain);
  if (jobs.empty() || sweep.repeats > 1) return offers;
  const std::string bed = bed_key(jobs.front().scene);
  const auto* damper = std::get_if<DamperScene>(&jobs.front().scene);
  if (bed.empty() || damper == nullptr || settle_key(jobs.front().scene).empty()) return offers;
  for (std::int64_t after = 0;;) {
    const std::vector<results::StoredMap> page = store.design_maps().maps_after(after, 100);
    if (page.empty()) break;
    after = page.back().map_id;
    for (const results::StoredMap& m : page) {
      const json doc = json::parse(m.map_json);
      if (!doc.contains("bed") || bed_key(io::parse_scene(doc["bed"].dump())) != bed) continue;
      Sweep answered = plain;
      answered.design_map = m.map_id;
      std::vector<Job> copy = jobs;
      DesignMapOffer offer;
      try {
        const DesignCurveSource source = design_curve_source(store, m.map_id);
        answer_from_map(answered, copy, source);  // every point inside the map
        offer.compared = source.validation.compared;
        offer.max_abs_error_dB = source.validation.max_abs_error_dB;
      } catch (const Error&) {
        continue;  // a point outside it, or another bed after all: no offer
      }
      offer.map_id = m.map_id;
      offer.target_dB = damper->numerics.accuracy_dB;
      offer.fits = offer.max_abs_error_dB && offer.target_dB && *offer.max_abs_error_dB <= *offer.target_dB;
      offers.push_back(offer);
    }
  }
  return offers;
}

std::int64_t answer_design_curve_jobs(results::Store& store, const Sweep& sweep,
                                      std::vector<Job>& jobs) {
  std::int64_t map_id = sweep.design_map;
  if (sweep.design_map_auto) {
    for (const DesignMapOffer& offer : design_map_offers(store, sweep)) {
      if (offer.fits) {
        map_id = offer.map_id;
        break;
      }
    }
  }
  if (map_id == 0) return 0;
  Sweep answered = sweep;
  answered.design_map = map_id;
  answer_from_map(answered, jobs, design_curve_source(store, map_id));
  return map_id;
}

}  // namespace granudamp::sweeper
