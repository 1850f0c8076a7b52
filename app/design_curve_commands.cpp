// granudamp characterise SCENE [--set PATH=VALUE]... --frequencies F1,F2,.. --accelerations
//     A1,A2,.. --out MAP.json [--threads N]
// granudamp predict --map MAP.json SCENE [--set PATH=VALUE]... [--format json|text]
//
// Design curves (docs/design-curves.md): the scene's bed characterised once on the
// prescribed rig by its apparent mass M(f, A), written as a map file; then any link and
// excitation of a scene answered from the map by the link's closed form, in milliseconds.
#include <CLI/CLI.hpp>
#include <cmath>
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

namespace granudamp::cli {
namespace {

using nlohmann::json;

constexpr const char* kMapFormat = "granudamp-apparent-mass-map";
constexpr int kMapFormatVersion = 1;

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

// The map file: the grid, one point per (frequency, acceleration) with M's two parts and
// the window-to-window spread, and what identifies the bed: the canonical rig scene it ran
// (granules, packing, bore, friction, restitution, numerics) and the engine version.
json map_to_json(const Characterisation& c, const DamperScene& rig) {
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
  }
  const ApparentMassMap map = c.map();
  return {{"format", kMapFormat},
          {"format_version", kMapFormatVersion},
          {"engine_version", kEngineVersion},
          {"bed", json::parse(io::canonical_scene_json(rig))},
          {"granule_count", c.points.empty() ? 0 : c.points.front().result.granule_count},
          {"granule_mass_kg", c.points.empty() ? 0.0 : c.points.front().result.granule_mass_kg},
          {"frequencies_Hz", map.frequencies_Hz()},
          {"accelerations_m_s2", map.accelerations_m_s2()},
          {"points", points},
          {"settle", {{"steps", c.settle.steps}, {"settle_time_s", c.settle.settle_time_s},
                      {"criterion_met", c.settle.criterion_met}}},
          {"wall_time_s", c.wall_time_s}};
}

ApparentMassMap map_from_json(const json& doc, const std::string& file) {
  auto refuse = [&](const std::string& pointer, const std::string& what, const std::string& accepted) {
    throw BadInput(Error(ErrorKind::refused, pointer, "--map " + file + ": " + what, accepted));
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
    // fields, with their pointers into the map file, travel as the cause.
    throw BadInput(with_cause(e, "", "--map " + file + " is refused", ""));
  }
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
  std::vector<std::string> sets;
  std::string frequencies, accelerations;
  int threads = 0;
};

int characterise(const CharacteriseArguments& args) {
  const DamperScene scene = load_damper(args.scene, args.sets);
  const CharacteriseGrid grid{parse_list(args.frequencies, "--frequencies"),
                              parse_list(args.accelerations, "--accelerations")};
  const CancelOnSignal cancel;
  ProgressReporter progress(stderr);
  RunOptions options;
  options.threads = args.threads;
  options.cancel = cancel.flag();
  options.on_progress = [&progress](const Progress& p) { progress.report(p); };
  DamperScene rig = scene;
  rig.link.model = LinkModel::prescribed;
  const Characterisation c = characterise_bed(
      rig, grid, options, [](std::size_t i, std::size_t n, const CharacterisedPoint& p) {
        std::cerr << "granudamp: characterise: point " << i + 1 << "/" << n << ": "
                  << p.frequency_Hz << " Hz, " << p.acceleration_m_s2 << " m/s^2: in phase "
                  << p.mass_kg.real() << " kg, dissipative " << -p.mass_kg.imag() << " kg ("
                  << p.result.stats.wall_time_s << " s)\n";
      });
  const json doc = map_to_json(c, rig);
  io::write_text(args.out, doc.dump(2) + "\n");
  std::cout << json({{"map", args.out.string()},
                     {"points", c.points.size()},
                     {"wall_time_s", c.wall_time_s}})
                   .dump(2)
            << '\n';
  return kExitOk;
}

struct PredictArguments {
  std::filesystem::path scene, map;
  std::vector<std::string> sets;
  std::string format = "json";
};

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

int predict(const PredictArguments& args) {
  const DamperScene scene = load_damper(args.scene, args.sets);
  json doc;
  try {
    doc = io::read_json(io::read_text(args.map, "map file"), args.map.string());
  } catch (const Error& e) {
    throw BadInput(with_cause(e, "", "--map " + args.map.string() + " is refused", ""));
  }
  const ApparentMassMap map = map_from_json(doc, args.map.string());
  std::vector<LinkPrediction> branches;
  try {
    branches = predict_link(scene.link, scene.excitation, map);
  } catch (const Error& e) {
    throw BadInput(e);
  }
  json out = prediction_json(branches.front());
  out["branches"] = json::array();
  for (const LinkPrediction& p : branches) out["branches"].push_back(prediction_json(p));
  out["bare_transmissibility_dB"] = bare_transmissibility_dB(scene.link, scene.excitation.frequency_Hz);
  out["frequency_Hz"] = scene.excitation.frequency_Hz;
  out["source"] = "design-curve";
  out["map"] = args.map.string();
  const auto engine = doc.find("engine_version");
  out["map_engine_version"] = engine != doc.end() && engine->is_string() ? *engine : json("");
  if (args.format == "text") {
    std::cout << "f = " << scene.excitation.frequency_Hz << " Hz, " << branches.size()
              << " branch(es) (design curve, " << args.map.string() << ")\n";
    for (const LinkPrediction& p : branches) {
      std::cout << "  T " << p.transmissibility_dB << " dB, D " << p.damping_effect_dB
                << " dB, |Z1| " << p.link_amplitude_m << " m, force "
                << p.contact_force_amplitude_N << " N" << (p.stable ? "" : " (unstable)") << "\n";
    }
  } else {
    std::cout << out.dump(2) << '\n';
  }
  return kExitOk;
}

}  // namespace

void add_design_curve_commands(CLI::App& app, Action& action) {
  auto c = std::make_shared<CharacteriseArguments>();
  CLI::App* ch = app.add_subcommand(
      "characterise", "Measure a bed's apparent mass M(f, A) on the prescribed rig; write a map");
  ch->add_option("scene", c->scene, "Damper scene whose bed is characterised")->required();
  ch->add_option("--set", c->sets, "Override a scene field (repeatable)")
      ->type_name("PATH=VALUE")
      ->allow_extra_args(false);
  ch->add_option("--frequencies", c->frequencies, "Drive frequencies (Hz), comma-separated")
      ->required();
  ch->add_option("--accelerations", c->accelerations,
                 "Link acceleration amplitudes (m/s^2), comma-separated")
      ->required();
  ch->add_option("--out", c->out, "The map file to write (JSON)")->required();
  ch->add_option("--threads", c->threads, "Worker threads")->check(CLI::Range(1, 1 << 16));
  ch->callback([c, &action] { action = [c] { return characterise(*c); }; });

  auto p = std::make_shared<PredictArguments>();
  CLI::App* pr = app.add_subcommand(
      "predict", "Answer a scene's link and excitation from a bed's map, by closed form");
  pr->add_option("scene", p->scene, "Damper scene: its link and excitation are used")->required();
  pr->add_option("--map", p->map, "A map file `granudamp characterise` wrote")->required();
  pr->add_option("--set", p->sets, "Override a scene field (repeatable)")
      ->type_name("PATH=VALUE")
      ->allow_extra_args(false);
  pr->add_option("--format", p->format, "json (default) or text")
      ->check(CLI::IsMember({"json", "text"}));
  pr->callback([p, &action] { action = [p] { return predict(*p); }; });
}

}  // namespace granudamp::cli
