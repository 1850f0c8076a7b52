// granudamp run SCENE.json [--set PATH=VALUE]... [--out DIR] [--threads N] [--vtk DIR]
//
// Loads the scene (overrides applied and checked before anything runs), simulates it,
// prints the result as one JSON object on stdout and, with --out, writes result.json,
// series.csv (damper scenes) and scene.json (the canonical scene that ran) there.
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cancel_on_signal.hpp"
#include "commands.hpp"
#include "engine/error.hpp"
#include "engine/io/files.hpp"
#include "engine/io/result_json.hpp"
#include "engine/io/scene_json.hpp"
#include "engine/io/vtk.hpp"
#include "engine/simulate.hpp"
#include "progress.hpp"
#include "sweeper/planning/plan_estimate.hpp"

namespace granudamp::cli {
namespace {

struct RunArguments {
  std::filesystem::path scene;
  std::vector<std::string> sets;
  std::optional<std::filesystem::path> out_dir;
  std::optional<std::filesystem::path> vtk_dir;
  int threads = 0;
};

void create_directory(const std::filesystem::path& dir, const char* option) {
  std::error_code error;
  std::filesystem::create_directories(dir, error);
  if (error || !std::filesystem::is_directory(dir)) {
    throw BadInput(std::string(option) + " " + dir.string() + ": cannot create the directory" +
                   (error ? ": " + error.message() : std::string()));
  }
}

// Everything that can be wrong with the input is found here, before the run starts. An
// Error goes up as it is: its kind picks the exit code (main.cpp), its fields stay fields.
Scene load_input(const RunArguments& args) {
  std::vector<io::Override> overrides;
  for (const std::string& set : args.sets) overrides.push_back(io::parse_override(set));
  Scene scene = io::load_scene(args.scene, overrides);
  if (args.out_dir) create_directory(*args.out_dir, "--out");
  return scene;
}

int run(const RunArguments& args) {
  const Scene scene = load_input(args);
  std::optional<io::SnapshotWriter> snapshots;
  try {
    if (args.vtk_dir) snapshots.emplace(*args.vtk_dir);
  } catch (const Error& e) {
    // The directory named is the input's fault (exit 2, as for --out); the writer's reason
    // travels as the cause.
    throw BadInput(with_cause(e, "", "--vtk " + args.vtk_dir->string() + " is refused", "",
                              ErrorKind::refused));
  }

  const CancelOnSignal cancel;
  nlohmann::json result;
  std::vector<SeriesSample> series;
  {
    ProgressReporter progress(stderr);
    RunOptions options;
    options.threads = args.threads;
    options.cancel = cancel.flag();
    options.on_progress = [&progress](const Progress& p) { progress.report(p); };
    if (snapshots) options.on_snapshot = [&snapshots](const Snapshot& s) { snapshots->write(s); };
    if (const auto* damper = std::get_if<DamperScene>(&scene)) {
      DamperResult r = run_damper(*damper, options);
      result = io::result_to_json(r);
      sweeper::add_accuracy_plan(result, scene);
      series = std::move(r.series);
    } else {
      result = io::result_to_json(run_particles(std::get<ParticleScene>(scene), options));
    }
  }
  if (snapshots) snapshots->finish();

  // The result goes to stdout first: a disk that cannot take the files loses nothing of
  // what was computed. The files are written whole or not at all (io::write_text), so a
  // previous run's files in the directory are never left truncated.
  std::cout << result.dump(2) << '\n';
  if (!std::cout.flush()) return kExitFailed;
  if (args.out_dir) {
    io::write_text(*args.out_dir / "result.json", result.dump(2) + "\n");
    io::write_text(*args.out_dir / "scene.json", io::scene_to_json(scene).dump(2) + "\n");
    if (std::holds_alternative<DamperScene>(scene)) {
      std::ostringstream csv;
      io::write_series_csv(csv, series);
      io::write_text(*args.out_dir / "series.csv", csv.str());
    }
  }
  return kExitOk;
}

}  // namespace

void add_run_command(CLI::App& app, Action& action) {
  auto args = std::make_shared<RunArguments>();
  CLI::App* run_app = app.add_subcommand("run", "Simulate one scene and print its result as JSON");
  run_app->add_option("scene", args->scene, "Scene file (schemas/scene.schema.json)")->required();
  run_app
      ->add_option("--set", args->sets,
                   "Override a scene field before the run, e.g. --set granules.mass_kg=1.45 "
                   "(repeatable; VALUE is JSON or a bare word)")
      ->type_name("PATH=VALUE")
      ->allow_extra_args(false);
  run_app->add_option("--out", args->out_dir,
                      "Directory for result.json, series.csv and scene.json (created)");
  run_app->add_option("--threads", args->threads, "Worker threads (default: OpenMP's choice)")
      ->check(CLI::Range(1, 1 << 16));
  run_app->add_option("--vtk", args->vtk_dir,
                      "Directory for ParaView snapshots (snapshot_NNNNNN.vtp, snapshots.pvd)");
  run_app->callback([args, &action] { action = [args] { return run(*args); }; });
}

}  // namespace granudamp::cli
