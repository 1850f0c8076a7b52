// granudamp plan SCENE|SWEEP|OPTIMISATION [--format text|json] [--allow-bed-changes]
//                [--workers N]
//
// Prints, before anything runs, the settings each job will use (the accuracy planner's
// choice where a scene sets numerics.accuracy_dB), the error they promise and the CPU
// time the cost model predicts, per job and in all (docs/accuracy.md "The planner").
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "sweeper/planning/plan_estimate.hpp"

namespace granudamp::cli {
namespace {

struct PlanArguments {
  std::string file;
  std::string format = "text";
  bool allow_bed_changes = false;
  int workers = 1;
};

int run(const PlanArguments& args) {
  const sweeper::Estimate estimate = sweeper::estimate_file(args.file, args.allow_bed_changes, args.workers);
  if (args.format == "json") {
    std::cout << sweeper::estimate_json(estimate).dump(2) << "\n";
  } else {
    std::cout << sweeper::estimate_text(estimate);
  }
  return std::cout.flush() ? kExitOk : kExitFailed;
}

}  // namespace

void add_plan_command(CLI::App& app, Action& action) {
  auto args = std::make_shared<PlanArguments>();
  CLI::App* plan_app = app.add_subcommand(
      "plan", "Show the settings, promised error and predicted CPU time before running");
  plan_app->add_option("file", args->file, "A scene, sweep or optimisation file")->required();
  plan_app->add_option("--format", args->format, "text or json (default text)")
      ->check(CLI::IsMember({"text", "json"}));
  plan_app->add_flag("--allow-bed-changes", args->allow_bed_changes,
                     "Also show the cheapest setting that changes the bed (reduced Young's "
                     "modulus) where the study measured one meeting the target");
  plan_app->add_option("--workers", args->workers,
                       "An optimisation's rungs' wall times on this many workers of one core "
                       "each, as --workers or Slurm's tasks at once would run them (default 1)")
      ->check(CLI::Range(1, 100000));
  plan_app->callback([args, &action] { action = [args] { return run(*args); }; });
}

}  // namespace granudamp::cli
