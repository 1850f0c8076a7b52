// granudamp characterise SCENE [--set PATH=VALUE]... --frequencies F1,F2,.. --accelerations
//     A1,A2,.. [--continuation [--step-s S]] [--db FILE] [--out MAP.json] [--threads N]
//     [--format json|text]
// granudamp predict SCENE --map MAP.json [--set PATH=VALUE]... [--format json|text]
// granudamp predict --db FILE --map ID --scene SCENE [--set PATH=VALUE]... [--format json|text]
// granudamp validate-map --db FILE --map ID [--format json|text]
// granudamp map-from-sweep --db FILE --sweep ID [--out MAP.json] [--format json|text]
//
// Design curves (docs/design-curves.md): the scene's bed characterised once on the
// prescribed rig by its apparent mass M(f, A), stored in a results store under the bed's
// identity (reused when the same bed on the same grid is asked for again) and/or written as
// a map file; then any link and excitation of a scene answered from the map by the link's
// closed form, in milliseconds.
#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cancel_on_signal.hpp"
#include "commands.hpp"
#include "engine/design_curve.hpp"
#include "engine/error.hpp"
#include "engine/io/files.hpp"
#include "engine/io/json_text.hpp"
#include "engine/io/result_json.hpp"
#include "engine/io/scene_json.hpp"
#include "progress.hpp"
#include "results/store.hpp"
#include "sweeper/design_curves/fast_path.hpp"
#include "sweeper/design_curves/maps.hpp"

namespace granudamp::cli {
namespace {

using nlohmann::json;

// The scene's Error goes up as it is: its kind picks the exit code (main.cpp), so that an
// unusable installed schema is a failure (1), not the scene's fault (2).
DamperScene load_damper(const std::filesystem::path& file, const std::vector<std::string>& sets) {
  std::vector<io::Override> overrides;
  for (const std::string& set : sets) overrides.push_back(io::parse_override(set));
  Scene scene = io::load_scene(file, overrides);
  auto* damper = std::get_if<DamperScene>(&scene);
  if (damper == nullptr) {
    throw BadInput("SCENE " + file.string() + " is a particle scene", "a damper scene");
  }
  return *damper;
}

std::vector<double> parse_list(const std::string& text, const char* option) {
  std::vector<double> values;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || item.empty() || !std::isfinite(v) || !(v > 0)) {
      throw BadInput(std::string(option) + ": \"" + item + "\" is not a number > 0",
                     "comma-separated numbers > 0 in increasing order, e.g. 200,215,230");
    }
    values.push_back(v);
  }
  for (std::size_t i = 1; i < values.size(); ++i) {
    if (!(values[i] > values[i - 1])) {
      throw BadInput(std::string(option) + ": the values are not in increasing order",
                     "comma-separated numbers > 0 in increasing order, each once");
    }
  }
  if (values.empty()) throw BadInput(std::string(option) + " is empty", "at least one number");
  return values;
}

struct CharacteriseArguments {
  std::filesystem::path scene, out;
  std::string db;
  std::vector<std::string> sets;
  std::string frequencies, accelerations;
  std::string format = "json";
  int threads = 0;
  bool continuation = false;
  double step_s = 0;
};

int characterise(const CharacteriseArguments& args) {
  if (args.db.empty() && args.out.empty()) {
    throw BadInput("characterise: neither --db nor --out is given: the map would be lost",
                   "--db FILE (store it, reused when asked for again), --out MAP.json, or both");
  }
  const DamperScene scene = load_damper(args.scene, args.sets);
  const CharacteriseGrid grid{parse_list(args.frequencies, "--frequencies"),
                              parse_list(args.accelerations, "--accelerations"), args.continuation,
                              args.step_s};
  if (args.step_s > 0 && !args.continuation) {
    throw BadInput("--step-s without --continuation: independent points each last the scene's "
                   "numerics.duration_s",
                   "--continuation --step-s S, or numerics.duration_s for independent points");
  }
  const CancelOnSignal cancel;
  ProgressReporter progress(stderr);
  RunOptions options;
  options.threads = args.threads;
  options.cancel = cancel.flag();
  options.on_progress = [&progress](const Progress& p) { progress.report(p); };
  const auto tell = [](std::size_t i, std::size_t n, const CharacterisedPoint& p) {
    std::cerr << "granudamp: characterise: point " << i + 1 << "/" << n << ": " << p.frequency_Hz
              << " Hz, " << p.acceleration_m_s2 << " m/s^2: in phase " << p.mass_kg.real()
              << " kg, dissipative " << -p.mass_kg.imag() << " kg (" << p.result.stats.wall_time_s
              << " s)\n";
  };
  json answer;
  json doc;
  if (!args.db.empty()) {
    results::Store store(args.db);
    const sweeper::CharacterisedMap made =
        sweeper::characterise_into(store, scene, grid, options, tell);
    if (made.reused) {
      std::cerr << "granudamp: characterise: reused map " << made.map_id << " of " << args.db
                << " (the same bed on the same grid by the same engine); nothing ran\n";
    }
    doc = made.document;
    answer["map_id"] = made.map_id;
    answer["reused"] = made.reused;
    answer["db"] = args.db;
  } else {
    const DamperScene bed = sweeper::map_bed(scene, grid);
    doc = sweeper::map_document(characterise_bed(bed, grid, options, tell), bed);
  }
  if (!args.out.empty()) {
    io::write_text(args.out, doc.dump(2) + "\n");
    answer["map"] = args.out.string();
  }
  answer["points"] = doc.at("points").size();
  answer["wall_time_s"] = doc.at("wall_time_s");
  if (args.format == "text") {
    std::cout << "map" << (answer.contains("map_id") ? " " + answer["map_id"].dump() : "")
              << (answer.value("reused", false) ? " (reused)" : "") << ": "
              << answer["points"].get<std::size_t>() << " points, "
              << answer["wall_time_s"].get<double>() << " s"
              << (args.out.empty() ? "" : ", written to " + args.out.string()) << "\n";
  } else {
    std::cout << answer.dump(2) << '\n';
  }
  return kExitOk;
}

struct PredictArguments {
  std::filesystem::path scene, scene_option;
  std::string map, db;
  std::vector<std::string> sets;
  std::string format = "json";
};

// --map ID of a store: a positive integer, or the refusal naming --map.
std::int64_t map_id_of(const std::string& text, const std::string& db) {
  std::int64_t id = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), id);
  if (ec != std::errc() || end != text.data() + text.size() || id < 1) {
    throw BadInput("--map " + text + ": with --db, --map is the id of a stored map",
                   "a map id (a positive integer) of " + db + ", as `granudamp characterise --db` "
                   "answers it (map_id)");
  }
  return id;
}

int predict(const PredictArguments& args) {
  if (!args.scene.empty() && !args.scene_option.empty()) {
    throw BadInput("predict: the scene is given twice (SCENE and --scene)", "one of them");
  }
  const std::filesystem::path scene_file = args.scene.empty() ? args.scene_option : args.scene;
  if (scene_file.empty()) throw BadInput("predict: no scene", "SCENE or --scene SCENE");
  const DamperScene scene = load_damper(scene_file, args.sets);
  json doc;
  std::string origin = "--map " + args.map;
  json where;  // what the answer says of the map it came from
  if (!args.db.empty()) {
    const std::int64_t id = map_id_of(args.map, args.db);
    require_existing_database(args.db);
    results::Store store(args.db, results::Store::Access::read_only);
    const std::optional<results::StoredMap> stored = store.design_maps().map(id);
    if (!stored) {
      throw BadInput("--map " + args.map + ": no map " + args.map + " in " + args.db,
                     "the id of a map `granudamp characterise --db " + args.db + "` stored");
    }
    doc = json::parse(stored->map_json);
    where = {{"map_id", id}};
  } else {
    try {
      doc = io::read_json(io::read_text(args.map, "map file"), args.map);
    } catch (const Error& e) {
      throw BadInput(with_cause(e, "", origin + " is refused", ""));
    }
    where = {{"map", args.map}};
  }
  json out;
  try {
    const ApparentMassMap map = sweeper::map_of_document(doc, origin);
    const auto engine = doc.find("engine_version");
    out = sweeper::prediction_answer(scene, map,
                                     engine != doc.end() && engine->is_string() ? *engine : json(""));
  } catch (const Error& e) {
    throw BadInput(e);
  }
  out.update(where);
  if (args.format == "text") {
    std::cout << "f = " << out["frequency_Hz"].get<double>() << " Hz, " << out["branches"].size()
              << " branch(es) (design curve, "
              << (args.db.empty() ? args.map : "map " + args.map + " of " + args.db) << ")\n";
    for (const json& p : out["branches"]) {
      std::cout << "  T " << p["transmissibility_dB"].get<double>() << " dB, D "
                << p["damping_effect_dB"].get<double>() << " dB, |Z1| "
                << p["link_amplitude_m"].get<double>() << " m, force "
                << p["contact_force_amplitude_N"].get<double>() << " N"
                << (p["stable"].get<bool>() ? "" : " (unstable)") << "\n";
    }
  } else {
    std::cout << out.dump(2) << '\n';
  }
  return kExitOk;
}

struct FromSweepArguments {
  std::string db;
  std::int64_t sweep = 0;
  std::filesystem::path out;
  std::string format = "json";
};

// The map a finished sweep of rig runs measured, stored (docs/design-curves.md
// "Characterising as a sweep").
int map_from_sweep(const FromSweepArguments& args) {
  require_existing_database(args.db);
  results::Store store(args.db);
  sweeper::CharacterisedMap made;
  try {
    made = sweeper::map_from_sweep(store, args.sweep);
  } catch (const Error& e) {
    throw BadInput(e);
  }
  json answer = {{"map_id", made.map_id}, {"reused", made.reused}, {"db", args.db},
                 {"points", made.document.at("points").size()},
                 {"wall_time_s", made.document.at("wall_time_s")}};
  if (!args.out.empty()) {
    io::write_text(args.out, made.document.dump(2) + "\n");
    answer["map"] = args.out.string();
  }
  if (args.format == "text") {
    std::cout << "map " << made.map_id << (made.reused ? " (reused)" : "") << ": "
              << answer["points"].get<std::size_t>() << " points from sweep " << args.sweep
              << (args.out.empty() ? "" : ", written to " + args.out.string()) << "\n";
  } else {
    std::cout << answer.dump(2) << '\n';
  }
  return kExitOk;
}

struct ValidateArguments {
  std::string db, map;
  std::string format = "json";
};

// The stored map against the coupled runs of its bed in the same store
// (docs/design-curves.md "Checked against coupled runs"): per run the coupled and the
// predicted damping effect and their difference; the largest and the RMS; what the runs
// and the map cost.
int validate_map(const ValidateArguments& args) {
  const std::int64_t id = map_id_of(args.map, args.db);
  require_existing_database(args.db);
  results::Store store(args.db, results::Store::Access::read_only);
  json out;
  try {
    out = sweeper::validation_json(sweeper::design_curve_source(store, id, "--map").validation);
  } catch (const Error& e) {
    throw BadInput(e);
  }
  out["map_id"] = id;
  if (args.format != "text") {
    std::cout << out.dump(2) << '\n';
    return kExitOk;
  }
  const auto number = [](const json& v, int precision) {
    if (!v.is_number()) return std::string("-");
    std::ostringstream text;
    text.setf(std::ios::fixed);
    text.precision(precision);
    text << v.get<double>();
    return text.str();
  };
  std::cout << "map " << id << " against " << out["runs"].get<int>()
            << " coupled run(s) of its bed, " << out["compared"].get<int>() << " inside the map\n";
  std::cout << "  job  model         f_Hz  a_m_s2  coupled_D_dB  predicted_D_dB  error_dB\n";
  for (const json& p : out["points"]) {
    char line[160];
    std::snprintf(line, sizeof line, "  %3lld  %-12s %5.0f  %6.3g  %12s  %14s  %8s",
                  static_cast<long long>(p["job_id"].get<std::int64_t>()),
                  p["link_model"].get<std::string>().c_str(), p["frequency_Hz"].get<double>(),
                  p["acceleration_m_s2"].get<double>(),
                  number(p["coupled_damping_effect_dB"], 3).c_str(),
                  number(p["predicted_damping_effect_dB"], 3).c_str(),
                  number(p["error_dB"], 3).c_str());
    std::cout << line << (p.contains("refused") ? "  (outside the map)" : "") << '\n';
  }
  std::cout << "  largest |error| " << number(out["max_abs_error_dB"], 3) << " dB, RMS "
            << number(out["rms_error_dB"], 3) << " dB; the compared runs took "
            << number(out["coupled_wall_time_s"], 0) << " s, the map "
            << number(out["map_wall_time_s"], 0) << " s\n";
  return kExitOk;
}

}  // namespace

void add_design_curve_commands(CLI::App& app, Action& action) {
  auto c = std::make_shared<CharacteriseArguments>();
  CLI::App* ch = app.add_subcommand(
      "characterise",
      "Measure a bed's apparent mass M(f, A) on the prescribed rig; store and/or write the map");
  ch->add_option("scene", c->scene, "Damper scene whose bed is characterised")->required();
  ch->add_option("--set", c->sets, "Override a scene field (repeatable)")
      ->type_name("PATH=VALUE")
      ->allow_extra_args(false);
  ch->add_option("--frequencies", c->frequencies, "Drive frequencies (Hz), comma-separated")
      ->required();
  ch->add_option("--accelerations", c->accelerations,
                 "Link acceleration amplitudes (m/s^2), comma-separated")
      ->required();
  ch->add_flag("--continuation", c->continuation,
               "One continuous run through the grid: each frequency's accelerations stepped up "
               "and down again from the bed the step before left, the way down giving each "
               "point's hysteresis (docs/design-curves.md \"Continuation\")");
  ch->add_option("--step-s", c->step_s,
                 "With --continuation: hold each step after the first this long (s; default: the "
                 "scene's numerics.duration_s, as the first)")
      ->check(CLI::PositiveNumber);
  ch->add_option("--db", c->db,
                 "Results database to store the map in (reused if it holds this bed on this grid)");
  ch->add_option("--out", c->out, "The map file to write (JSON)");
  ch->add_option("--threads", c->threads, "Worker threads")->check(CLI::Range(1, 1 << 16));
  ch->add_option("--format", c->format, "json (default) or text")
      ->check(CLI::IsMember({"json", "text"}));
  ch->callback([c, &action] { action = [c] { return characterise(*c); }; });

  auto p = std::make_shared<PredictArguments>();
  CLI::App* pr = app.add_subcommand(
      "predict", "Answer a scene's link and excitation from a bed's map, by closed form");
  pr->add_option("scene", p->scene, "Damper scene: its link and excitation are used");
  pr->add_option("--scene", p->scene_option, "The same, as an option");
  pr->add_option("--map", p->map,
                 "A map file `granudamp characterise` wrote; with --db, a stored map's id")
      ->required();
  pr->add_option("--db", p->db, "Results database holding the map (then --map is its id)");
  pr->add_option("--set", p->sets, "Override a scene field (repeatable)")
      ->type_name("PATH=VALUE")
      ->allow_extra_args(false);
  pr->add_option("--format", p->format, "json (default) or text")
      ->check(CLI::IsMember({"json", "text"}));
  pr->callback([p, &action] { action = [p] { return predict(*p); }; });

  auto fs = std::make_shared<FromSweepArguments>();
  CLI::App* fr = app.add_subcommand(
      "map-from-sweep", "Store the map a finished sweep of rig runs measured (resumable characterisation)");
  fr->add_option("--db", fs->db, "Results database holding the sweep")->required();
  fr->add_option("--sweep", fs->sweep, "The sweep's id")->required()->check(CLI::PositiveNumber);
  fr->add_option("--out", fs->out, "Also write the map file");
  fr->add_option("--format", fs->format, "json (default) or text")
      ->check(CLI::IsMember({"json", "text"}));
  fr->callback([fs, &action] { action = [fs] { return map_from_sweep(*fs); }; });

  auto v = std::make_shared<ValidateArguments>();
  CLI::App* va = app.add_subcommand(
      "validate-map", "Measure a stored map against the coupled runs of its bed in the store");
  va->add_option("--db", v->db, "Results database holding the map and the coupled runs")->required();
  va->add_option("--map", v->map, "The stored map's id")->required();
  va->add_option("--format", v->format, "json (default) or text")
      ->check(CLI::IsMember({"json", "text"}));
  va->callback([v, &action] { action = [v] { return validate_map(*v); }; });
}

}  // namespace granudamp::cli
