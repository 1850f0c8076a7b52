// Optimisation descriptions: reading, checking, the normal form, and the stored
// optimisation as a JSON document. The run itself is in optimisation_run.cpp.
#include "sweeper/optimise/optimisation.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <variant>

#include "engine/accuracy_plan.hpp"
#include "engine/io/files.hpp"
#include "engine/io/json_text.hpp"
#include "engine/io/result_json.hpp"
#include "engine/simulate.hpp"
#include "jsonschema/pointer.hpp"
#include "jsonschema/validator.hpp"
#include "results/fields.hpp"
#include "sweeper/design_curves/fast_path.hpp"
#include "sweeper/sweeps/description_json.hpp"
#include "sweeper/optimise/optimisation_internal.hpp"

namespace granudamp::sweeper {
namespace {

using nlohmann::json;


void flatten_names(const json& value, const std::string& name, std::set<std::string>& out) {
  if (value.is_object()) {
    for (const auto& [key, member] : value.items()) {
      flatten_names(member, name.empty() ? key : name + "." + key, out);
    }
  } else if (value.is_number() || value.is_boolean()) {
    out.insert(name);
  }
}

std::string at_variable(std::size_t i, const char* field) {
  return "/variables/" + std::to_string(i) + "/" + field;
}

// What a design map's answer holds that an objective or a constraint may name
// (sweeper/design_curves/fast_path.hpp): the link's response, not the bed's inner state.
const std::vector<std::string>& design_curve_quantities() {
  static const std::vector<std::string> names = {
      "damping_effect_dB",         "transmissibility_dB",       "bare_transmissibility_dB",
      "link_amplitude_m",          "link_acceleration_m_s2",    "contact_force_amplitude_N",
      "apparent_mass_kg.in_phase", "apparent_mass_kg.dissipative"};
  return names;
}

// An optimisation answered from a design map: only the link and the excitation vary, once
// each (no fidelities, repeats or confirmation: a closed form has no noise to average), and
// it asks only for what a map's answer holds.
void check_design_curve_optimisation(const Optimisation& opt, const json& doc) {
  const std::string map = "design map " + std::to_string(opt.design_map);
  for (std::size_t i = 0; i < opt.variables.size(); ++i) {
    check_design_curve_field(opt.variables[i].pointer, opt.variables[i].path,
                             at_variable(i, "path"), map);
  }
  for (const char* field : {"fidelities", "confirm"}) {
    if (doc.contains(field)) {
      throw Error(ErrorKind::refused, std::string("/") + field,
                  std::string("is of DEM runs; ") + map + " answers by closed form",
                  std::string("no ") + field + " with design_map");
    }
  }
  if (opt.repeats > 1) {
    throw Error(ErrorKind::refused, "/repeats",
                std::to_string(opt.repeats) + " repeats of a closed form would be one answer as many times",
                "repeats 1 (or none) with design_map");
  }
  const std::vector<std::string>& quantities = design_curve_quantities();
  const auto check = [&](const std::string& quantity, const std::string& at) {
    if (std::find(quantities.begin(), quantities.end(), quantity) != quantities.end()) return;
    throw Error(ErrorKind::refused, at, echoed(quantity) + " is not in the answer of " + map,
                "with design_map, one of " + join_words(quantities, ", "));
  };
  check(opt.objective.quantity, "/objective/quantity");
  for (std::size_t i = 0; i < opt.constraints.size(); ++i) {
    check(opt.constraints[i].quantity, "/constraints/" + std::to_string(i) + "/path");
  }
}

}  // namespace

const std::set<std::string>& result_quantities() {
  static const std::set<std::string> names = [] {
    DamperResult r;  // every optional present, so that every name is listed
    r.steady_state_time_s = 0;
    r.apparent_mass_kg = 0;
    r.apparent_mass_phase_deg = 0;
    r.dissipated_power_W = 0;
    Uncertainty u;
    u.drift_dB = 0;
    u.setting_dB = 0;
    r.uncertainty = u;
    std::set<std::string> out;
    flatten_names(io::result_to_json(r), "", out);
    return out;
  }();
  return names;
}

const std::vector<std::string>& accepted_algorithms() {
  // Derivative-free NLopt algorithms only: an evaluation is a simulation, without a
  // gradient. Each finds the closed-form optimum of tests/optimise_test.cpp.
  // (Not GN_ESCH: it stops far from that optimum; not LN_NEWUOA_BOUND: it refuses one
  // variable, and LN_BOBYQA is its successor.)
  static const std::vector<std::string> names = {
      "GN_DIRECT", "GN_DIRECT_L", "GN_ORIG_DIRECT", "GN_ORIG_DIRECT_L", "GN_CRS2_LM", "GN_ISRES",
      "LN_SBPLX",  "LN_BOBYQA",   "LN_COBYLA",      "LN_NELDERMEAD",    "LN_PRAXIS"};
  return names;
}

bool supports_inequality_constraints(const std::string& algorithm) {
  return algorithm == "LN_COBYLA" || algorithm == "GN_ISRES" || algorithm == "GN_ORIG_DIRECT" ||
         algorithm == "GN_ORIG_DIRECT_L";
}

io::Override design_override(const DesignVariable& variable, double value) {
  return number_override(variable.path, variable.pointer, value);
}

double middle(const DesignVariable& v) {
  return v.scale == Scale::log ? std::sqrt(v.lower * v.upper) : 0.5 * (v.lower + v.upper);
}

Grid default_grid(const Optimisation& o) {
  const std::size_t d = o.variables.size();
  const int half = std::max(1, (o.max_evaluations - o.confirm_designs) / 2);
  const int n = std::max(
      2, static_cast<int>(std::floor(std::pow(half, 1.0 / static_cast<double>(d)) + 1e-9)));
  Grid grid;
  if (std::pow(n, static_cast<double>(d)) <= half) {
    grid.per_axis = n;
    const std::size_t count =
        static_cast<std::size_t>(std::llround(std::pow(n, static_cast<double>(d))));
    for (std::size_t p = 0; p < count; ++p) {
      std::vector<double> u(d);
      std::size_t rest = p;
      for (std::size_t a = d; a-- > 0;) {
        u[a] = (static_cast<double>(rest % static_cast<std::size_t>(n)) + 0.5) / n;
        rest /= static_cast<std::size_t>(n);
      }
      grid.points.push_back(std::move(u));
    }
    return grid;
  }
  // Point k takes level (k g_a mod m) of variable a, with generators g_a coprime to m so
  // that each variable runs through all m levels.
  const int m = half;
  grid.per_axis = m;
  // (More variables than such numbers below m take them again in turn.)
  std::vector<int> coprime;
  for (int g = 1; g <= m; ++g) {
    if (std::gcd(g, m) == 1) coprime.push_back(g);
  }
  for (int k = 0; k < m; ++k) {
    std::vector<double> u(d);
    for (std::size_t a = 0; a < d; ++a) {
      const int g = coprime[a % coprime.size()];
      u[a] = (static_cast<double>((k * g) % m) + 0.5) / m;
    }
    grid.points.push_back(std::move(u));
  }
  return grid;
}

std::optional<std::string> uncertainty_quantity(const std::string& quantity) {
  // The result's naming rule (docs/results.md "The error bar"): X_dB has X_uncertainty_dB.
  constexpr std::string_view unit = "_dB";
  if (!quantity.ends_with(unit)) return std::nullopt;
  const std::string name =
      quantity.substr(0, quantity.size() - unit.size()) + "_uncertainty" + std::string(unit);
  if (!result_quantities().contains(name)) return std::nullopt;
  return name;
}

std::vector<RungPlan> plan_rungs(const Optimisation& o) {
  const int top = std::max<int>(1, static_cast<int>(o.fidelities.size())) - 1;
  // Each job costed as the base scene at that fidelity (the design values change it).
  const auto job_cpu_s = [&](int f) {
    const Scene scene =
        o.base_scene.load(o.fidelities.empty() ? std::vector<io::Override>{} : o.fidelities[f].set);
    const auto* damper = std::get_if<DamperScene>(&scene);
    return damper == nullptr ? 0.0 : cost_as_given(*damper).predicted_cpu_s;
  };
  const auto rung = [&](std::string name, int f, int evaluations, int runs) {
    RungPlan r;
    r.name = std::move(name);
    r.fidelity = f;
    r.evaluations = evaluations;
    r.jobs_per_evaluation = runs * jobs_per_run(o);
    r.jobs = evaluations * r.jobs_per_evaluation;
    r.job_cpu_s = job_cpu_s(f);
    r.cpu_s = r.jobs * r.job_cpu_s;
    return r;
  };
  std::vector<RungPlan> plan;
  plan.push_back(rung("base scene at " + fidelity_name(o, top), top, 1, o.repeats));
  plan.back().evaluations = 0;  // not counted against the budget
  const int search = o.max_evaluations - o.confirm_designs;
  int left = search;
  int n = std::min<int>(left, static_cast<int>(default_grid(o).points.size()));
  if (o.algorithm != "default") {
    plan.push_back(rung(o.algorithm + " at " + fidelity_name(o, 0), 0, search, o.repeats));
    plan.back().one_at_a_time = true;
    left = 0;
  } else {
    plan.push_back(rung("grid at " + fidelity_name(o, 0), 0, n, o.repeats));
    left -= n;
    for (int f = 1; f <= top; ++f) {
      n = std::min(left, std::max(1, static_cast<int>(std::ceil(o.fidelities[f - 1].keep * n - 1e-9))));
      plan.push_back(rung("promoted to " + fidelity_name(o, f), f, n, o.repeats));
      left -= n;
    }
    plan.push_back(rung("polish at " + fidelity_name(o, top) + " (at most)", top, left, o.repeats));
    plan.back().one_at_a_time = true;
  }
  if (o.confirm_designs > 0) {
    // The first `repeats` runs of each are the ones it had: reused, not run again.
    plan.push_back(rung("confirm at " + fidelity_name(o, top), top, o.confirm_designs,
                        o.confirm_repeats - o.repeats));
  }
  return plan;
}

Optimisation parse_optimisation(std::string_view json_text, const std::filesystem::path& base_dir,
                                std::string_view origin) {
  return parse_optimisation(parse_description_json(json_text, origin), base_dir);
}

Optimisation parse_optimisation(const DescriptionJson& parsed,
                                const std::filesystem::path& base_dir) {
  const json& doc = parsed.doc;
  check_against_schema(doc, "optimisation");
  const nlohmann::ordered_json ordered = parsed.in_order();

  Optimisation opt;
  opt.name = doc["name"];

  // The base scene and `set`, checked exactly as a sweep's (the same pointers: /scene,
  // /set/PATH); the one job of a sweep without axes is the base scene in canonical form.
  {
    nlohmann::ordered_json base_sweep = {{"name", opt.name}, {"scene", ordered["scene"]}};
    if (ordered.contains("set")) base_sweep["set"] = ordered["set"];
    const Sweep sweep = parse_sweep(description_of(std::move(base_sweep)), base_dir);
    opt.base_scene_json = expand(sweep).front().record.scene_json;
    opt.base_scene = io::SceneDocument::parse(opt.base_scene_json, "the optimisation's base scene");
  }
  const json base = json::parse(opt.base_scene_json);
  if (base.value("kind", "") != "damper") {
    throw Error(ErrorKind::refused, "/scene",
                "is a " + base.value("kind", std::string("?")) + " scene",
                "a damper scene: kind \"damper\"");
  }

  // Variables: the path, the bounds, and every bound applied through the scene loader.
  std::set<std::string> pointers;
  for (std::size_t i = 0; i < doc["variables"].size(); ++i) {
    const json& v = doc["variables"][i];
    DesignVariable variable;
    variable.path = v["path"];
    variable.lower = v["lower"];
    variable.upper = v["upper"];
    if (v.contains("start")) variable.start = v["start"].get<double>();
    variable.scale = v.value("scale", "linear") == "log" ? Scale::log : Scale::linear;
    try {
      variable.pointer = io::pointer_of_path(variable.path);
    } catch (const Error& e) {
      throw with_cause(e, at_variable(i, "path"), echoed(variable.path) + " is not a scene path",
                       "");
    }
    if (!pointers.insert(variable.pointer).second) {
      throw Error(ErrorKind::refused, at_variable(i, "path"),
                  echoed(variable.path) + " is already a design variable", "each field once");
    }
    const json::json_pointer pointer(variable.pointer);
    if (base.contains(pointer) && !base.at(pointer).is_number()) {
      throw Error(ErrorKind::refused, at_variable(i, "path"),
                  echoed(variable.path) + " is " + io::value_words(base.at(pointer)) +
                      " in the base scene, not a number",
                  "a numeric scene field, e.g. granules.mass_kg, granules.friction_wall");
    }
    if (variable.lower == variable.upper) {
      throw Error(ErrorKind::refused, at_variable(i, "upper"),
                  "the bounds are empty: lower = upper = " + number_text(variable.lower),
                  "upper above lower; to fix a field, put it in \"set\"");
    }
    if (variable.lower > variable.upper) {
      throw Error(ErrorKind::refused, at_variable(i, "lower"),
                  number_text(variable.lower) + " is above upper = " + number_text(variable.upper),
                  "lower below upper");
    }
    if (variable.scale == Scale::log && variable.lower <= 0) {
      throw Error(ErrorKind::refused, at_variable(i, "lower"),
                  number_text(variable.lower) + " with scale \"log\"",
                  "lower > 0, or scale \"linear\"");
    }
    if (variable.start && (*variable.start < variable.lower || *variable.start > variable.upper)) {
      throw Error(
          ErrorKind::refused, at_variable(i, "start"),
          number_text(*variable.start) + " is outside the bounds",
          "a number from " + number_text(variable.lower) + " to " + number_text(variable.upper));
    }
    const std::vector<std::pair<const char*, double>> probes = {{"lower", variable.lower},
                                                                {"upper", variable.upper}};
    for (const auto& [field, value] : probes) {
      try {
        const Scene scene = opt.base_scene.load({design_override(variable, value)});
        std::visit([](const auto& s) { granudamp::check_runnable(s); }, scene);
      } catch (const Error& e) {
        if (e.kind() == ErrorKind::unknown_path) {
          throw with_cause(e, at_variable(i, "path"),
                           echoed(variable.path) + " names no field of the scene", "/scene",
                           ErrorKind::unknown_path);
        }
        throw with_cause(e, at_variable(i, field),
                         echoed(variable.path) + " = " + value_text(value) + " is refused",
                         "/scene");
      }
    }
    opt.variables.push_back(std::move(variable));
  }
  // Every variable must hold its value with all applied: not two alternatives such as
  // granules.mass_kg and granules.fill_ratio.
  json point;  // the scene at the middle of every variable's bounds
  {
    std::vector<io::Override> all;
    for (const DesignVariable& v : opt.variables) all.push_back(design_override(v, middle(v)));
    try {
      point = io::scene_to_json(opt.base_scene.load(all));
    } catch (const Error& e) {
      throw with_cause(e, "/variables",
                       "the middle of the bounds together is not a valid scene", "/scene");
    }
    for (std::size_t i = 0; i < opt.variables.size(); ++i) {
      const DesignVariable& v = opt.variables[i];
      const json::json_pointer pointer(v.pointer);
      if (!point.contains(pointer) || !point.at(pointer).is_number()) {
        throw Error(ErrorKind::refused, at_variable(i, "path"),
                    echoed(v.path) + " is overridden by a later variable",
                    "not two alternatives such as granules.mass_kg and granules.fill_ratio");
      }
    }
  }

  // The objective.
  const json& objective = doc["objective"];
  opt.objective.quantity = objective["quantity"];
  opt.objective.goal = objective["goal"] == "minimise" ? Goal::minimise : Goal::maximise;
  const std::string reduce = objective.value("reduce", "mean");
  opt.objective.reduce = reduce == "min"   ? Reduce::min
                         : reduce == "max" ? Reduce::max
                                           : Reduce::mean;
  const std::set<std::string>& quantities = result_quantities();
  const std::string quantity_list =
      "damping_effect_dB, transmissibility_dB, bare_transmissibility_dB, link_amplitude_m, "
      "granule_mass_kg, contact_force_amplitude_N.total, energy.dissipated_friction_J, ... "
      "(docs/results.md, result.json)";
  if (!quantities.contains(opt.objective.quantity)) {
    throw Error(ErrorKind::refused, "/objective/quantity",
                opt.objective.quantity + " is not a result quantity", quantity_list);
  }
  if (objective.contains("band")) {
    Band band{objective["band"]["start"], objective["band"]["stop"],
              static_cast<int>(
                  io::checked_integer(objective["band"]["num"], "/objective/band/num", 1, 1000))};
    if (band.num > 1 && !(band.start_Hz < band.stop_Hz)) {
      throw Error(ErrorKind::refused, "/objective/band",
                  "start " + number_text(band.start_Hz) + " Hz is not below stop " +
                      number_text(band.stop_Hz) + " Hz",
                  "start < stop, or num 1");
    }
    for (const DesignVariable& v : opt.variables) {
      if (v.pointer == "/excitation/frequency_Hz") {
        throw Error(ErrorKind::refused, "/objective/band",
                    "the band sets excitation.frequency_Hz, which is a design variable",
                    "one of the two");
      }
    }
    for (const double f : {band.start_Hz, band.stop_Hz}) {
      try {
        opt.base_scene.load(
            {number_override("excitation.frequency_Hz", "/excitation/frequency_Hz", f)});
      } catch (const Error& e) {
        throw with_cause(e, "/objective/band",
                         "the band's frequency " + number_text(f) + " Hz is refused", "/scene");
      }
    }
    opt.objective.band = band;
  }

  // Constraints: a design variable's field tightens its bounds; a result quantity is an
  // inequality constraint; a scene field no variable changes is checked once, here; a
  // scene value the design changes through an alternative is its result quantity.
  const json constraints = doc.value("constraints", json::array());
  for (std::size_t i = 0; i < constraints.size(); ++i) {
    const std::string at = "/constraints/" + std::to_string(i);
    const std::string path = constraints[i]["path"];
    std::optional<double> min, max;
    if (constraints[i].contains("min")) min = constraints[i]["min"].get<double>();
    if (constraints[i].contains("max")) max = constraints[i]["max"].get<double>();
    if (min && max && *min > *max) {
      throw Error(ErrorKind::refused, at + "/min",
                  number_text(*min) + " is above max = " + number_text(*max), "min <= max");
    }
    if (quantities.contains(path)) {
      opt.constraints.push_back({path, min, max});
      continue;
    }
    std::string pointer;
    try {
      pointer = io::pointer_of_path(path);
    } catch (const Error&) {
    }
    const auto variable =
        std::find_if(opt.variables.begin(), opt.variables.end(),
                     [&](const DesignVariable& v) { return v.pointer == pointer; });
    if (variable != opt.variables.end()) {
      const double lower = std::max(variable->lower, min.value_or(variable->lower));
      const double upper = std::min(variable->upper, max.value_or(variable->upper));
      if (!(lower < upper)) {
        throw Error(ErrorKind::refused, at,
                    "leaves " + echoed(path) + " no room: its bounds " +
                        number_text(variable->lower) + " to " + number_text(variable->upper) +
                        " become " + number_text(lower) + " to " + number_text(upper),
                    "a constraint that overlaps the variable's bounds");
      }
      variable->lower = lower;
      variable->upper = upper;
      if (variable->start) variable->start = std::clamp(*variable->start, lower, upper);
      continue;
    }
    if (!pointer.empty() && point.contains(json::json_pointer(pointer)) &&
        point.at(json::json_pointer(pointer)).is_number()) {
      const double value = point.at(json::json_pointer(pointer)).get<double>();
      if ((min && value < *min) || (max && value > *max)) {
        throw Error(ErrorKind::refused, at,
                    echoed(path) + " is " + number_text(value) +
                        " in the base scene and no design variable changes it, so no design "
                        "meets the constraint",
                    "a design variable on " + echoed(path) + ", or bounds that admit " +
                        number_text(value));
      }
      continue;  // always met
    }
    // A scene value the design changes through an alternative (the mass of a fill ratio):
    // the result quantity the field list names for what the engine made of it.
    const results::fields::SceneField* field = results::fields::scene_field(path);
    if (field != nullptr && !field->realised_as.empty()) {
      opt.constraints.push_back({std::string(field->realised_as), min, max});
      continue;
    }
    throw Error(
        ErrorKind::refused, at + "/path",
        echoed(path) + " is neither a result quantity nor a numeric field of the base scene",
        "a result quantity: " + quantity_list +
            "; or a scene field such as a design variable's path");
  }

  // The algorithm and its stopping rules.
  opt.algorithm = doc.value("algorithm", "default");
  const std::vector<std::string>& algorithms = accepted_algorithms();
  if (opt.algorithm != "default" &&
      std::find(algorithms.begin(), algorithms.end(), opt.algorithm) == algorithms.end()) {
    throw Error(ErrorKind::refused, "/algorithm",
                "\"" + opt.algorithm + "\" is not an accepted algorithm",
                "\"default\", " + join_words(algorithms, ", "));
  }
  // The schema's bounds, kept again by the conversion: its "integer" admits 1e300.
  opt.max_evaluations =
      static_cast<int>(io::checked_integer(doc["max_evaluations"], "/max_evaluations", 1, 100000));
  opt.repeats = doc.contains("repeats")
                    ? static_cast<int>(io::checked_integer(doc["repeats"], "/repeats", 1, 1000))
                    : 1;
  opt.seed = doc.contains("seed") ? io::checked_unsigned(doc["seed"], "/seed", io::kMaxSeed) : 1;
  opt.xtol_rel = doc.value("xtol_rel", 1e-3);
  opt.ftol_abs = doc.value("ftol_abs", 0.0);
  opt.ftol_rel = doc.value("ftol_rel", 0.0);
  opt.max_wall_time_s = doc.value("max_wall_time_s", 0.0);
  opt.max_cpu_hours = doc.value("max_cpu_hours", 0.0);

  // The fidelity ladder: each rung's overrides checked through the scene loader, as `set`
  // is, and never on a design variable's field (the design would overwrite it).
  if (doc.contains("fidelities")) {
    if (opt.algorithm != "default") {
      throw Error(ErrorKind::refused, "/fidelities",
                  "fidelities with algorithm \"" + opt.algorithm + "\"",
                  "the default algorithm (its grid is screened at the lowest fidelity and "
                  "promoted), or no fidelities");
    }
    const nlohmann::ordered_json& rungs = ordered["fidelities"];
    for (std::size_t i = 0; i < rungs.size(); ++i) {
      const std::string at = "/fidelities/" + std::to_string(i);
      Fidelity fidelity;
      fidelity.name = rungs[i].value("name", "fidelity " + std::to_string(i + 1));
      fidelity.keep = rungs[i].value("keep", 1.0 / 3);
      for (const auto& [path, value] : rungs[i]["set"].items()) {
        const std::string set_at = jsonschema::child_pointer(at + "/set", path);
        try {
          fidelity.set.push_back(io::make_override(path, json(value), path + "=" + value.dump()));
        } catch (const Error& e) {
          throw with_cause(e, set_at, path + " cannot be set", "/scene");
        }
        for (const DesignVariable& v : opt.variables) {
          if (v.pointer == fidelity.set.back().pointer) {
            throw Error(ErrorKind::refused, set_at, path + " is a design variable",
                        "a setting no variable changes, e.g. numerics.duration_s");
          }
        }
      }
      try {
        const Scene scene = opt.base_scene.load(fidelity.set);
        std::visit([](const auto& sc) { granudamp::check_runnable(sc); }, scene);
      } catch (const Error& e) {
        throw with_cause(e, at + "/set", "the base scene at " + fidelity.name + " is refused",
                         "/scene");
      }
      opt.fidelities.push_back(std::move(fidelity));
    }
  }
  if (doc.contains("confirm")) {
    opt.confirm_designs = static_cast<int>(
        io::checked_integer(doc["confirm"]["designs"], "/confirm/designs", 1, 100));
    opt.confirm_repeats = static_cast<int>(
        io::checked_integer(doc["confirm"]["repeats"], "/confirm/repeats", 2, 1000));
    if (opt.confirm_repeats <= opt.repeats) {
      throw Error(ErrorKind::refused, "/confirm/repeats",
                  std::to_string(opt.confirm_repeats) + " is not more than repeats = " +
                      std::to_string(opt.repeats),
                  "more runs than every evaluation already has: at least " +
                      std::to_string(opt.repeats + 1));
    }
    if (opt.confirm_designs >= opt.max_evaluations) {
      throw Error(ErrorKind::refused, "/confirm/designs",
                  std::to_string(opt.confirm_designs) + " confirmations leave none of the " +
                      std::to_string(opt.max_evaluations) + " evaluations for the search",
                  "fewer than max_evaluations");
    }
  }

  if (doc.contains("design_map") && doc["design_map"] == "auto") {
    opt.design_map_auto = true;  // nothing to refuse: what no map answers runs as DEM
  } else if (doc.contains("design_map")) {
    opt.design_map = io::checked_integer(doc["design_map"], "/design_map", 1,
                                         std::numeric_limits<std::int64_t>::max());
    check_design_curve_optimisation(opt, doc);
  }

  // The normal form: a valid description itself, so parse_optimisation reproduces it.
  json normal = doc;
  normal.erase("description");
  // Another engine version is another optimisation: its stored history is not replayed.
  normal["engine_version"] = kEngineVersion;
  normal.erase("set");
  normal["scene"] = base;
  normal["algorithm"] = opt.algorithm;
  normal["repeats"] = opt.repeats;
  normal["seed"] = opt.seed;
  normal["xtol_rel"] = opt.xtol_rel;
  normal["ftol_abs"] = opt.ftol_abs;
  normal["ftol_rel"] = opt.ftol_rel;
  normal["max_wall_time_s"] = opt.max_wall_time_s;
  normal["objective"]["reduce"] = reduce;
  for (json& v : normal["variables"]) {
    if (!v.contains("scale")) v["scale"] = "linear";
  }
  if (!normal.contains("constraints")) normal["constraints"] = json::array();
  // (Fields that came with version 12 are written only where given, so that a description
  // without them keeps the normal form, and the stored optimisation, it had.)
  for (std::size_t i = 0; i < opt.fidelities.size(); ++i) {
    normal["fidelities"][i]["name"] = opt.fidelities[i].name;
    normal["fidelities"][i]["keep"] = opt.fidelities[i].keep;
  }
  opt.description_json = normal.dump();
  return opt;
}

Optimisation load_optimisation(const std::filesystem::path& file) {
  const std::filesystem::path base = file.parent_path().empty() ? "." : file.parent_path();
  return parse_optimisation(io::read_text(file, "optimisation file"), base, file.string());
}

std::int64_t auto_design_map(results::Store& store, const Optimisation& o) {
  if (!o.design_map_auto || !o.fidelities.empty() || o.repeats > 1 || o.confirm_designs > 0) return 0;
  const std::vector<std::string>& quantities = design_curve_quantities();
  const auto answered = [&](const std::string& q) {
    return std::find(quantities.begin(), quantities.end(), q) != quantities.end();
  };
  if (!answered(o.objective.quantity)) return 0;
  for (const ResultConstraint& c : o.constraints) {
    if (!answered(c.quantity)) return 0;
  }
  // The design space's corners (and the band): a map that answers them answers every
  // design between, its grid being a box in frequency and link acceleration... except
  // where a design between the corners shakes the bed harder or softer than any corner
  // (a resonance inside the bounds): that design's evaluation is then refused and
  // recorded as the design's failure, as a DEM job's failure is.
  Sweep space;
  space.name = o.name;
  space.scene = o.base_scene;
  for (const DesignVariable& v : o.variables) {
    space.axes.push_back({v.path, v.pointer, {v.lower, v.upper}});
  }
  if (o.objective.band) {
    space.axes.push_back({"excitation.frequency_Hz", "/excitation/frequency_Hz",
                          band_frequencies(*o.objective.band)});
  }
  for (const DesignMapOffer& offer : design_map_offers(store, space)) {
    if (offer.fits) return offer.map_id;
  }
  return 0;
}

std::int64_t queue_optimisation(results::Store& store, const Optimisation& optimisation) {
  if (optimisation.design_map != 0) {
    // The map, and that it answers the base scene (its bed, its excitation), before anything
    // is stored: the same checks a sweep of the base scene with the map has.
    Sweep base;
    base.name = optimisation.name;
    base.scene = optimisation.base_scene;
    base.design_map = optimisation.design_map;
    std::vector<Job> jobs = expand(base);
    answer_design_curve_jobs(store, base, jobs);
  }
  return store.optimisations().create_optimisation(optimisation.name,
                                                   optimisation.description_json);
}

std::string optimisation_json(results::Store& store, std::int64_t optimisation_id,
                              bool with_history) {
  const std::optional<results::OptimisationRecord> record =
      store.optimisations().optimisation(optimisation_id);
  if (!record) {
    throw Error("", "there is no optimisation " + std::to_string(optimisation_id));
  }
  const json description = json::parse(record->description_json);
  const auto optional_number = [](const std::optional<double>& value) {
    return value ? json(*value) : json(nullptr);
  };
  // The variables in the description's order (a design object's keys are sorted), with
  // the bounds as written.
  json variables = json::array();
  for (const json& v : description["variables"]) {
    variables.push_back({{"path", v["path"]},
                         {"lower", v["lower"]},
                         {"upper", v["upper"]},
                         {"scale", v.value("scale", "linear")}});
  }
  const json fidelities = description.value("fidelities", json::array());
  const int top = std::max<int>(1, static_cast<int>(fidelities.size())) - 1;
  const bool maximise = description["objective"]["goal"] == "maximise";
  json history = json::array();
  json best = nullptr;
  const std::vector<results::IterationRecord> iterations =
      store.optimisations().iterations(optimisation_id);
  // What ran at each fidelity, in the ladder's order.
  json rungs = json::array();
  for (int f = 0; f <= top; ++f) {
    rungs.push_back({{"name", fidelities.empty() ? json("the scene") : fidelities[f]["name"]},
                     {"fidelity", f},
                     {"evaluations", 0},
                     {"planned_cpu_s", 0.0}});
  }
  double planned_cpu_s = 0;
  if (!record->base_json.empty()) {
    planned_cpu_s += json::parse(record->base_json).value("planned_cpu_s", 0.0);
  }
  for (const results::IterationRecord& it : iterations) {
    json row = {{"evaluation", it.evaluation},
                {"design", json::parse(it.design_json)},
                {"objective", optional_number(it.objective)},
                {"scatter", optional_number(it.scatter)},
                {"uncertainty", optional_number(it.uncertainty)},
                {"constraints", json::parse(it.constraints_json)},
                {"feasible", it.feasible},
                {"best_so_far", optional_number(it.best_so_far)},
                {"sweep_id", it.sweep_id > 0 ? json(it.sweep_id) : json(nullptr)},
                {"fidelity", it.fidelity},
                {"repeats", it.repeats},
                {"stage", it.stage},
                {"planned_cpu_s", it.planned_cpu_s}};
    if (!it.error.empty()) row["error"] = it.error;
    if (record->best_evaluation && *record->best_evaluation == it.evaluation) {
      best = {{"evaluation", it.evaluation},       {"design", row["design"]},
              {"objective", row["objective"]},     {"scatter", row["scatter"]},
              {"uncertainty", row["uncertainty"]}, {"repeats", it.repeats},
              {"constraints", row["constraints"]}, {"sweep_id", row["sweep_id"]}};
    }
    if (it.fidelity >= 0 && it.fidelity <= top) {
      json& r = rungs[static_cast<std::size_t>(it.fidelity)];
      r["evaluations"] = r["evaluations"].get<int>() + 1;
      r["planned_cpu_s"] = r["planned_cpu_s"].get<double>() + it.planned_cpu_s;
    }
    planned_cpu_s += it.planned_cpu_s;
    history.push_back(std::move(row));
  }
  // The optimum set: the designs of the top fidelity the data cannot tell from the best,
  // each by its latest evaluation (a confirmation supersedes the run it had), once the
  // confirmation has begun only among the confirmed.
  json optimum_set = json::array();
  if (record->best_evaluation) {
    const auto confirmed = std::any_of(iterations.begin(), iterations.end(),
                                       [](const results::IterationRecord& it) { return it.stage == "confirm"; });
    std::map<std::string, const results::IterationRecord*> latest;  // by design
    for (const results::IterationRecord& it : iterations) {
      if (it.fidelity != top || !it.feasible || !it.objective) continue;
      if (confirmed && it.stage != "confirm") continue;
      latest[json::parse(it.design_json).dump()] = &it;
    }
    const results::IterationRecord* b = nullptr;
    for (const results::IterationRecord& it : iterations) {
      if (it.evaluation == *record->best_evaluation) b = &it;
    }
    if (b != nullptr && b->objective) {
      const double best_value = *b->objective, best_u = b->uncertainty.value_or(0);
      std::vector<int> members;
      for (const auto& [design, it] : latest) {
        const auto minimised = [maximise](double v) { return maximise ? -v : v; };
        if (!better_beyond_noise(minimised(best_value), best_u, minimised(*it->objective),
                                 it->uncertainty.value_or(0))) {
          members.push_back(it->evaluation);
        }
      }
      std::sort(members.begin(), members.end());
      optimum_set = members;
    }
  }
  json out = {
      {"id", record->optimisation_id},
      {"name", record->name},
      {"status", results::to_string(record->status)},
      {"algorithm", description["algorithm"]},
      {"quantity", description["objective"]["quantity"]},
      {"variables", variables},
      {"goal", description["objective"]["goal"]},
      {"evaluations", history.size()},
      {"max_evaluations", description["max_evaluations"]},
      {"best", best},
      {"optimum_set", optimum_set},
      {"rungs", rungs},
      {"planned_cpu_s", planned_cpu_s},
      {"base", record->base_json.empty() ? json(nullptr) : json::parse(record->base_json)},
      {"history", history},
      {"created_unix_s", record->created_unix_s},
      {"started_unix_s", record->started_unix_s > 0 ? json(record->started_unix_s) : json(nullptr)},
      {"finished_unix_s",
       record->finished_unix_s > 0 ? json(record->finished_unix_s) : json(nullptr)}};
  if (!record->error.empty()) out["error"] = record->error;
  if (!with_history) out.erase("history");
  return out.dump();
}

}  // namespace granudamp::sweeper
