#include "sweeper/sweeps/sweep.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>

#include "engine/accuracy_plan.hpp"
#include "engine/error.hpp"
#include "engine/io/files.hpp"
#include "engine/io/json_text.hpp"
#include "engine/simulate.hpp"
#include "jsonschema/pointer.hpp"
#include "jsonschema/validator.hpp"
#include "results/digest.hpp"
#include "results/fields.hpp"
#include "sweeper/sweeps/description_json.hpp"

namespace granudamp::sweeper {
namespace {

using nlohmann::json;

// ---------------------------------------------------------------------------------------
// The schema, from the same directory as the scene schema (GRANUDAMP_SCHEMA_DIR).

using io::read_text;
using io::schema_dir;


// ---------------------------------------------------------------------------------------
// Values

// Range points are rounded to 12 significant digits, so that 0.1 + 2 * 0.1 is 0.3 and a
// range names the same jobs as a list of the numbers it prints.
double tidy(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.12g", value);
  return std::strtod(text, nullptr);
}

using jsonschema::child_pointer;

using jsonschema::is_within;

// How many points the axis at `at` lays out, checked before any is computed so that a
// step of 1e-12 is refused by count, not by running out of memory.
std::size_t range_count(const json& axis, const std::string& at, std::size_t limit) {
  if (axis.contains("values")) return axis["values"].size();
  if (axis.contains("num")) {
    const std::int64_t num = io::checked_integer(axis["num"], at + "/num", 1, kMaxJobsLimit);
    if (static_cast<std::size_t>(num) > limit) {
      throw TooManyJobs(at + "/num",
                        "lays out " + std::to_string(num) + " values, more than the job limit of " +
                            std::to_string(limit),
                        "a smaller num");
    }
    return static_cast<std::size_t>(num);
  }
  const double start = axis["start"].get<double>(), stop = axis["stop"].get<double>();
  const double step = axis["step"].get<double>();
  const bool log = axis.value("scale", "linear") == "log";
  const double intervals =
      log ? std::abs(std::log(stop / start)) / std::log(step) : std::abs(stop - start) / step;
  // A step that lands on stop up to rounding includes it.
  const double count = std::floor(intervals * (1 + 1e-9) + 1e-9) + 1;
  if (!(count <= static_cast<double>(limit))) {
    throw Error(ErrorKind::refused, at + "/step",
                "lays out " + (std::isfinite(count) ? number_text(count) : "too") +
                    " values, more than the job limit of " + std::to_string(limit),
                "a larger step, or num");
  }
  return static_cast<std::size_t>(count);
}

std::vector<double> axis_values(const json& axis, std::size_t count) {
  if (axis.contains("values")) return axis["values"].get<std::vector<double>>();
  const double start = axis["start"].get<double>(), stop = axis["stop"].get<double>();
  const bool log = axis.value("scale", "linear") == "log";
  std::vector<double> values(count);
  if (axis.contains("num")) {
    // num points, start and stop exactly, equal differences (or ratios) between.
    for (std::size_t i = 0; i < count; ++i) {
      const double f = count == 1 ? 0 : static_cast<double>(i) / static_cast<double>(count - 1);
      values[i] = log ? std::exp(std::log(start) + f * (std::log(stop) - std::log(start)))
                      : start + f * (stop - start);
    }
    values.back() = count == 1 ? start : stop;
    values.front() = start;
  } else {
    // From start towards stop by step (a ratio for log), while not past stop.
    const double step = axis["step"].get<double>();
    const double direction = stop >= start ? 1 : -1;
    for (std::size_t i = 0; i < count; ++i) {
      const double k = static_cast<double>(i);
      values[i] =
          log ? start * std::pow(direction > 0 ? step : 1 / step, k) : start + direction * k * step;
    }
  }
  for (double& v : values) v = tidy(v);
  return values;
}

// ---------------------------------------------------------------------------------------
// Scenes

Scene make_scene(const Sweep& sweep, const std::vector<io::Override>& overrides) {
  return sweep.scene.load(overrides);
}

io::Override axis_override(const Axis& axis, double value) {
  return number_override(axis.path, axis.pointer, value);
}

std::uint64_t& seed_of(Scene& scene) {
  return std::visit([](auto& s) -> std::uint64_t& { return s.numerics.seed; }, scene);
}

void check_axis_path(const Axis& axis, const json& base, const std::string& at) {
  const json::json_pointer pointer(axis.pointer);
  if (base.contains(pointer) && !base.at(pointer).is_number()) {
    throw Error(ErrorKind::refused, at + "/path",
                echoed(axis.path) + " is " + io::value_words(base.at(pointer)) +
                    " in the base scene, not a number",
                "a numeric scene field, e.g. granules.mass_kg, excitation.acceleration_m_s2");
  }
}

// The axis forms, checked before the schema because its oneOf would only say that none
// of three alternatives matched.
void check_axis_form(const json& axis, const std::string& at) {
  if (!axis.is_object()) return;  // the schema says what an axis is
  const auto given = [&](std::initializer_list<const char*> names) {
    std::vector<std::string> present;
    for (const char* name : names) {
      if (axis.contains(name)) present.emplace_back(name);
    }
    return present;
  };
  const std::string accepted =
      "\"values\": [...], or \"start\", \"stop\" and one of \"num\", \"step\"";
  if (axis.contains("values")) {
    const std::vector<std::string> range = given({"start", "stop", "num", "step", "scale"});
    if (!range.empty()) {
      throw InvalidDescription(at,
                               "gives values and " + join_words(range, ", ") +
                                   ", but an axis is either a list or a range",
                               accepted);
    }
    return;
  }
  const std::vector<std::string> range = given({"start", "stop", "num", "step"});
  if (range.empty()) throw InvalidDescription(at, "gives neither values nor a range", accepted);
  if (given({"start", "stop"}).size() != 2 || given({"num", "step"}).size() != 1) {
    throw InvalidDescription(at, "gives " + join_words(range, ", ") + ", which is not a range",
                             accepted);
  }
}

// A sweep answered from a design map (docs/design-curves.md "The fast path"): only the
// link's and the excitation's fields swept, and one repeat. (`set` may hold anything: what
// it does to the bed is checked against the map's bed when the jobs are answered.)
void check_design_curve_sweep(const Sweep& sweep) {
  for (std::size_t i = 0; i < sweep.axes.size(); ++i) {
    check_design_curve_field(sweep.axes[i].pointer, sweep.axes[i].path,
                             "/axes/" + std::to_string(i) + "/path",
                             "design map " + std::to_string(sweep.design_map));
  }
  if (sweep.repeats > 1) {
    throw Error(ErrorKind::refused, "/repeats",
                std::to_string(sweep.repeats) +
                    " repeats of a closed form would be one answer as many times",
                "repeats 1 (or none) with design_map");
  }
}

}  // namespace

json value_json(double value) {
  if (value == std::trunc(value) && std::abs(value) < 9.007199254740992e15) {
    return static_cast<long long>(value);
  }
  return value;
}

std::string value_text(double value) {
  return value_json(value).dump();
}

io::Override number_override(const std::string& path, const std::string& pointer, double value) {
  io::Override o;
  o.pointer = pointer;
  o.value = value_json(value);
  o.source = echoed(path + "=" + o.value.dump());  // the messages' "from --set ..." words
  return o;
}

std::string dotted_path(const std::string& pointer) {
  std::string dotted;  // appended in place: linear in the pointer's length
  for (const std::string& token :
       jsonschema::split_pointer(pointer).value_or(std::vector<std::string>{})) {
    if (!dotted.empty()) dotted += '.';
    dotted += token;
  }
  return dotted;
}

std::string job_identity(const std::string& canonical_scene_json) {
  return results::sha256_hex(canonical_scene_json + "\n" + kEngineVersion);
}

std::string settle_key(const Scene& scene) {
  const auto* damper = std::get_if<DamperScene>(&scene);
  if (damper == nullptr || !damper->granules.packing_file.empty()) return "";
  const GranulesSpec& g = damper->granules;
  if ((g.count && *g.count == 0) || (g.mass_kg && *g.mass_kg == 0) ||
      (g.fill_ratio && *g.fill_ratio == 0)) {
    return "";
  }
  return job_identity(io::canonical_scene_json(settle_inputs(*damper)));
}

DescriptionJson parse_description_json(std::string_view json_text, std::string_view origin) {
  try {
    return description_of(io::read_ordered_json(json_text, origin));
  } catch (const Error& e) {
    throw InvalidDescription(e.fields());
  }
}

DescriptionJson description_of(nlohmann::ordered_json ordered) {
  DescriptionJson parsed;
  parsed.doc = json(ordered);  // a copy of the tree, not a second parse of the text
  parsed.ordered = std::move(ordered);
  return parsed;
}

DescriptionJson description_of(nlohmann::json doc) {
  DescriptionJson parsed;
  parsed.doc = std::move(doc);
  return parsed;
}

void check_against_schema(const json& doc, const std::string& schema) {
  const std::vector<jsonschema::Violation> violations = io::schema_validator(schema).validate(doc);
  if (violations.empty()) return;
  std::vector<ErrorField> fields;
  for (const jsonschema::Violation& v : violations)
    fields.push_back({v.pointer, v.message, v.accepted});
  throw InvalidDescription(std::move(fields));
}

Sweep parse_sweep(std::string_view json_text, const std::filesystem::path& base_dir,
                  std::string_view origin, int most_jobs) {
  return parse_sweep(parse_description_json(json_text, origin), base_dir, most_jobs);
}

Sweep parse_sweep(const DescriptionJson& parsed, const std::filesystem::path& base_dir,
                  int most_jobs) {
  const json& doc = parsed.doc;
  if (doc.is_object() && doc.contains("axes") && doc["axes"].is_array()) {
    for (std::size_t i = 0; i < doc["axes"].size(); ++i) {
      check_axis_form(doc["axes"][i], "/axes/" + std::to_string(i));
    }
  }
  check_against_schema(doc, "sweep");
  const nlohmann::ordered_json ordered = parsed.in_order();

  Sweep sweep;
  sweep.name = doc["name"];
  sweep.combine = doc.value("combine", "grid") == "zip" ? Combine::zip : Combine::grid;
  sweep.max_jobs =
      doc.contains("max_jobs")
          ? static_cast<int>(io::checked_integer(doc["max_jobs"], "/max_jobs", 1, kMaxJobsLimit))
          : std::min(kDefaultMaxJobs, most_jobs);
  if (sweep.max_jobs > most_jobs) {
    throw TooManyJobs("/max_jobs",
                      "asks for up to " + std::to_string(sweep.max_jobs) +
                          " jobs, more than one sweep may lay out here, " +
                          std::to_string(most_jobs),
                      "max_jobs up to " + std::to_string(most_jobs) +
                          "; the limit is serve's --max-jobs-per-request or sweep's --max-jobs");
  }
  sweep.repeats =
      doc.contains("repeats")
          ? static_cast<int>(io::checked_integer(doc["repeats"], "/repeats", 1, kMaxJobsLimit))
          : 1;
  const std::size_t limit = static_cast<std::size_t>(sweep.max_jobs);
  const std::string limit_words =
      "the job limit of " + std::to_string(limit) +
      (doc.contains("max_jobs")
           ? " (max_jobs)"
           : (limit < kDefaultMaxJobs ? " (this server's)" : " (the default)"));

  // The base scene: a file or inline, then `set`.
  if (doc["scene"].is_string()) {
    std::filesystem::path file = doc["scene"].get<std::string>();
    if (file.is_relative()) file = (base_dir / file).lexically_normal();
    std::error_code unreadable;  // a name the system refuses (too long) is not a file either
    if (!std::filesystem::is_regular_file(file, unreadable)) {
      throw Error(ErrorKind::refused, "/scene", echoed(file.string()) + " is not a file",
                  "a scene file, relative to the sweep file's directory, or an inline scene "
                  "object");
    }
    sweep.scene_file = file;
    try {
      sweep.scene = io::SceneDocument::read(file);
    } catch (const Error& e) {
      throw with_cause(e, "/scene", file.string() + " is not a scene file", "/scene");
    }
  } else {
    sweep.scene = io::SceneDocument::of(doc["scene"]);
  }
  nlohmann::ordered_json inline_doc = ordered;
  inline_doc["scene"] = sweep.scene.document();
  sweep.inline_json = inline_doc.dump();
  std::vector<std::string> set_keys;
  if (ordered.contains("set")) {
    for (const auto& [path, value] : ordered["set"].items()) {
      const std::string at = child_pointer("/set", path);
      try {
        io::Override o = io::make_override(path, json(value), path + "=" + value.dump());
        sweep.set.push_back(std::move(o));
        set_keys.push_back(at);
      } catch (const Error& e) {
        throw with_cause(e, at, echoed(path) + " cannot be set", "/scene");
      }
    }
  }
  Scene base;
  try {
    base = make_scene(sweep, sweep.set);
  } catch (const Error& e) {
    // Blame the last `set` entry that wrote where the scene complains, else the scene.
    for (std::size_t i = sweep.set.size(); i-- > 0;) {
      const std::string& wrote = sweep.set[i].pointer;
      if (is_within(e.pointer(), wrote) ||
          (e.kind() == ErrorKind::unknown_path && is_within(wrote, e.pointer()))) {
        throw with_cause(e, set_keys[i], "the scene refuses this value", "/scene");
      }
    }
    if (sweep.scene_file.empty()) throw e.within("/scene");
    throw with_cause(e, "/scene", sweep.scene_file.string() + " is not a valid scene", "/scene");
  }
  const json base_json = io::scene_to_json(base);

  // Axes: how many points first, then each value through the scene loader.
  const json axes = doc.value("axes", json::array());
  // Counted in double: a product beyond 2^53 is over any limit, exact or not.
  std::vector<std::string> sizes;
  double points = 1;
  for (std::size_t i = 0; i < axes.size(); ++i) {
    const std::string at = "/axes/" + std::to_string(i);
    const std::size_t count = range_count(axes[i], at, limit);
    sizes.push_back(std::to_string(count));
    if (sweep.combine == Combine::zip) {
      if (i > 0 && static_cast<double>(count) != points) {
        throw Error(ErrorKind::refused, at,
                    "has " + std::to_string(count) + " values but /axes/0 has " + sizes.front(),
                    "with combine \"zip\", axes of equal length");
      }
      points = static_cast<double>(count);
    } else {
      points *= static_cast<double>(count);
    }
  }
  const double total = points * sweep.repeats;
  if (total > static_cast<double>(limit)) {
    const std::string shape =
        (axes.empty()
             ? "1"
             : join_words(sizes, sweep.combine == Combine::zip ? " zipped with " : " x ")) +
        " points" +
        (sweep.repeats > 1 ? ", " + std::to_string(sweep.repeats) + " repeats each" : "");
    throw TooManyJobs(
        axes.empty() ? "/repeats" : "/axes",
        "expands to " + (total < 1e15 ? std::to_string(std::llround(total)) : number_text(total)) +
            " jobs (" + shape + "), more than " + limit_words + "; nothing was queued",
        "fewer points, or a larger max_jobs");
  }
  sweep.job_count = static_cast<std::size_t>(total);

  json axes_out = json::array();
  for (std::size_t i = 0; i < axes.size(); ++i) {
    const std::string at = "/axes/" + std::to_string(i);
    Axis axis;
    axis.path = axes[i]["path"];
    try {
      axis.pointer = io::pointer_of_path(axis.path);
    } catch (const Error& e) {
      throw with_cause(e, at + "/path", echoed(axis.path) + " is not a scene path", "");
    }
    check_axis_path(axis, base_json, at);
    axis.values = axis_values(axes[i], range_count(axes[i], at, limit));
    for (std::size_t j = 0; j < axis.values.size(); ++j) {
      const std::string value_at =
          axes[i].contains("values") ? at + "/values/" + std::to_string(j) : at;
      std::vector<io::Override> overrides = sweep.set;
      overrides.push_back(axis_override(axis, axis.values[j]));
      try {
        make_scene(sweep, overrides);
      } catch (const Error& e) {
        if (e.kind() == ErrorKind::unknown_path) {
          throw with_cause(e, at + "/path", echoed(axis.path) + " names no field of the scene",
                           "/scene", ErrorKind::unknown_path);
        }
        throw with_cause(e, value_at,
                         echoed(axis.path) + " = " + value_text(axis.values[j]) +
                             (axes[i].contains("values")
                                  ? ""
                                  : " (value " + std::to_string(j + 1) + " of the range)") +
                             " is refused",
                         "/scene");
      }
    }
    axes_out.push_back({{"path", axis.path}, {"values", axis.values}});
    sweep.axes.push_back(std::move(axis));
  }
  // Every axis must still hold its value once all are applied: two axes on one path, or
  // on alternatives (mass_kg and fill_ratio), would leave one without effect.
  if (!sweep.axes.empty()) {
    std::vector<io::Override> first_point = sweep.set;
    for (std::size_t i = 0; i < sweep.axes.size(); ++i) {
      first_point.push_back(axis_override(sweep.axes[i], sweep.axes[i].values.front()));
    }
    json point_json;
    try {
      point_json = io::scene_to_json(make_scene(sweep, first_point));
    } catch (const Error& e) {
      throw with_cause(e, "/axes", "the first point of the axes together is not a valid scene",
                       "/scene");
    }
    for (std::size_t i = 0; i < sweep.axes.size(); ++i) {
      const Axis& axis = sweep.axes[i];
      const json::json_pointer pointer(axis.pointer);
      if (!point_json.contains(pointer) || !point_json.at(pointer).is_number() ||
          point_json.at(pointer).get<double>() != axis.values.front()) {
        throw Error(ErrorKind::refused, "/axes/" + std::to_string(i) + "/path",
                    echoed(axis.path) + " is overridden by a later axis",
                    "each field on one axis, and not two alternatives such as granules.mass_kg "
                    "and granules.fill_ratio");
      }
    }
    // Two axes on one field whose first values agree pass the check above, and would make
    // two values of one parameter per job (the store keeps one per path; it was SQLite's
    // UNIQUE constraint as a 500): refused as above, at the first of the two.
    for (std::size_t i = 0; i < sweep.axes.size(); ++i) {
      for (std::size_t k = i + 1; k < sweep.axes.size(); ++k) {
        if (sweep.axes[k].pointer == sweep.axes[i].pointer) {
          throw Error(ErrorKind::refused, "/axes/" + std::to_string(i) + "/path",
                      echoed(sweep.axes[i].path) + " is swept again by /axes/" + std::to_string(k),
                      "each field on one axis; put all its values on that one");
        }
      }
    }
  }
  json description = {{"name", sweep.name},
                      {"scene", base_json},
                      {"axes", axes_out},
                      {"combine", sweep.combine == Combine::zip ? "zip" : "grid"},
                      {"repeats", sweep.repeats}};
  if (doc.contains("design_map") && doc["design_map"] == "auto") {
    sweep.design_map_auto = true;  // nothing to refuse: what no map answers runs as DEM
    description["design_map"] = "auto";
  } else if (doc.contains("design_map")) {
    sweep.design_map = io::checked_integer(doc["design_map"], "/design_map", 1,
                                           std::numeric_limits<std::int64_t>::max());
    check_design_curve_sweep(sweep);
    description["design_map"] = sweep.design_map;  // absent otherwise: old hashes hold
  }
  sweep.description_json = description.dump();
  return sweep;
}

Sweep load_sweep(const std::filesystem::path& file, int most_jobs) {
  const std::filesystem::path base = file.parent_path().empty() ? "." : file.parent_path();
  return parse_sweep(read_text(file, "sweep file"), base, file.string(), most_jobs);
}

std::vector<Job> expand(const Sweep& sweep) {
  std::size_t points = sweep.axes.empty() ? 1 : (sweep.combine == Combine::zip ? 0 : 1);
  for (const Axis& axis : sweep.axes) {
    points = sweep.combine == Combine::zip ? axis.values.size() : points * axis.values.size();
  }
  std::vector<Job> jobs;
  jobs.reserve(points * static_cast<std::size_t>(sweep.repeats));
  std::vector<std::size_t> index(sweep.axes.size(), 0);
  for (std::size_t p = 0; p < points; ++p) {
    // Grid: p in mixed radix, the last axis the fastest digit. Zip: every axis at p.
    std::size_t rest = p;
    for (std::size_t a = sweep.axes.size(); a-- > 0;) {
      if (sweep.combine == Combine::zip) {
        index[a] = p;
      } else {
        index[a] = rest % sweep.axes[a].values.size();
        rest /= sweep.axes[a].values.size();
      }
    }
    std::vector<io::Override> overrides = sweep.set;
    std::vector<std::pair<std::string, double>> swept;
    std::vector<std::string> words;
    for (std::size_t a = 0; a < sweep.axes.size(); ++a) {
      const Axis& axis = sweep.axes[a];
      const double value = axis.values[index[a]];
      overrides.push_back(axis_override(axis, value));
      swept.emplace_back(dotted_path(axis.pointer), value);
      words.push_back(axis.path + "=" + value_text(value));
    }
    Scene point;
    try {
      point = make_scene(sweep, overrides);
    } catch (const Error& e) {
      // Each value passed alone (parse_sweep); together they can still clash.
      throw with_cause(e, "/axes",
                       "the point " + join_words(words, ", ") + " (job " +
                           std::to_string(jobs.size()) + ") is not a valid scene",
                       "/scene");
    }
    const std::uint64_t base_seed = seed_of(point);
    if (base_seed > io::kMaxSeed - static_cast<std::uint64_t>(sweep.repeats - 1)) {
      throw Error(ErrorKind::refused, "/repeats",
                  std::to_string(sweep.repeats) + " repeats from numerics.seed " +
                      std::to_string(base_seed) + " pass the largest seed, " +
                      std::to_string(io::kMaxSeed),
                  "a smaller seed or fewer repeats");
    }
    // The cost model's CPU time, the same for every repeat: it weighs the job in the time
    // a sweep has left. A particle scene is not predicted (0), nor a bed the estimate
    // cannot place (the job reports that itself when it runs, as before).
    double predicted_cpu_s = 0;
    if (const auto* damper = std::get_if<DamperScene>(&point)) {
      try {
        predicted_cpu_s = cost_as_given(*damper).predicted_cpu_s;
      } catch (const Error&) {
        predicted_cpu_s = 0;
      }
    }
    for (int r = 0; r < sweep.repeats; ++r) {
      Job job{point, {}};
      seed_of(job.scene) = base_seed + static_cast<std::uint64_t>(r);
      results::NewJob& record = job.record;
      record.scene_json = io::canonical_scene_json(job.scene);
      record.identity = job_identity(record.scene_json);
      record.settle_key = settle_key(job.scene);
      record.repeat = r;
      record.predicted_cpu_s = predicted_cpu_s;
      record.parameters = swept;
      const json scene_json = io::scene_to_json(job.scene);
      // Every field of the field list (the results view's scene columns) the scene has.
      for (const results::fields::SceneField& field : results::fields::scene_fields()) {
        const std::string path(field.path);
        const std::string pointer = io::pointer_of_path(path);
        const bool listed =
            std::any_of(swept.begin(), swept.end(), [&](const auto& s) { return s.first == path; });
        if (listed && path != "numerics.seed") continue;
        if (!scene_json.contains(json::json_pointer(pointer))) continue;
        const json& value = scene_json.at(json::json_pointer(pointer));
        if (!value.is_number()) continue;
        if (listed) {
          // A swept seed: the column shows the seed that ran, repeats included.
          for (auto& s : record.parameters) {
            if (s.first == path) s.second = value.get<double>();
          }
          continue;
        }
        record.parameters.emplace_back(path, value.get<double>());
      }
      // The fields the list derives from others (the excitation level the scene left out).
      results::fields::add_derived(record.parameters);
      jobs.push_back(std::move(job));
    }
  }
  return jobs;
}

}  // namespace granudamp::sweeper

namespace granudamp::sweeper {

void check_runnable(const Sweep& sweep, const std::vector<Job>& jobs) {
  for (std::size_t j = 0; j < jobs.size(); ++j) {
    try {
      std::visit([](const auto& scene) { granudamp::check_runnable(scene); }, jobs[j].scene);
    } catch (const Error& e) {
      throw blamed_on_sweep(sweep, jobs, j, e, "cannot run; nothing was queued");
    }
  }
}

const std::vector<std::string>& design_curve_fields() {
  static const std::vector<std::string> fields = {
      "/link/mass_kg",          "/link/stiffness_N_per_m",       "/link/damping_Ns_per_m",
      "/link/model",            "/excitation/frequency_Hz",      "/excitation/acceleration_m_s2",
      "/excitation/amplitude_m"};
  return fields;
}

bool is_design_curve_field(const std::string& pointer) {
  const std::vector<std::string>& fields = design_curve_fields();
  return std::find(fields.begin(), fields.end(), pointer) != fields.end();
}

void check_design_curve_field(const std::string& pointer, const std::string& path,
                              const std::string& at, const std::string& map) {
  if (is_design_curve_field(pointer)) return;
  std::vector<std::string> names;
  for (const std::string& field : design_curve_fields()) names.push_back(dotted_path(field));
  throw Error(ErrorKind::refused, at,
              echoed(path) + " is no field of the link or the excitation, and " + map +
                  " answers only those",
              "with design_map, only " + join_words(names, ", ") +
                  "; a field of the bed is another map (granudamp characterise), and the "
                  "numerics have no part in a closed form");
}

Error blamed_on_sweep(const Sweep& sweep, const std::vector<Job>& jobs, std::size_t j,
                      const Error& e, const std::string& what) {
  {
    {
      // Blame what set the field: an axis, then a `set` entry, else the base scene.
      std::string at = "/scene" + e.pointer();
      for (std::size_t i = sweep.set.size(); i-- > 0;) {
        if (is_within(e.pointer(), sweep.set[i].pointer)) {
          at = child_pointer("/set", dotted_path(sweep.set[i].pointer));
          break;
        }
      }
      for (std::size_t i = 0; i < sweep.axes.size(); ++i) {
        if (is_within(e.pointer(), sweep.axes[i].pointer)) at = "/axes/" + std::to_string(i);
      }
      std::string point;  // the job's values of the axes
      // Not a structured binding: clang 14 (the fuzz build) cannot capture one.
      for (const auto& parameter : jobs[j].record.parameters) {
        const std::string& path = parameter.first;
        const double value = parameter.second;
        const bool swept = std::any_of(sweep.axes.begin(), sweep.axes.end(), [&](const Axis& a) {
          return dotted_path(a.pointer) == path;
        });
        if (swept) point += (point.empty() ? "" : ", ") + path + " = " + number_text(value);
      }
      return with_cause(e, at,
                        "job " + std::to_string(j + 1) + " of " + std::to_string(jobs.size()) +
                            (point.empty() ? "" : " (" + point + ")") + " " + what,
                        "/scene");
    }
  }
}

}  // namespace granudamp::sweeper
