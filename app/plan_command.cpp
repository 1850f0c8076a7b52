// granudamp plan SCENE|SWEEP|OPTIMISATION [--format text|json] [--allow-bed-changes]
//                [--workers N] [--db FILE]
//
// Prints, before anything runs, the settings each job will use (the accuracy planner's
// choice where a scene sets numerics.accuracy_dB), the error they promise and the CPU
// time the cost model predicts, per job and in all (docs/accuracy.md "The planner"); with
// --db, for a sweep, the stored design maps that would answer it by closed form
// (docs/design-curves.md "The fast path").
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "results/store.hpp"
#include "sweeper/planning/plan_estimate.hpp"

namespace granudamp::cli {
namespace {

struct PlanArguments {
  std::string file, db;
  std::string format = "text";
  bool allow_bed_changes = false;
  int workers = 1;
};

int run(const PlanArguments& args) {
  sweeper::Estimate estimate = sweeper::estimate_file(args.file, args.allow_bed_changes, args.workers);
  if (!args.db.empty() && estimate.kind == "sweep") {
    // The accuracy planner's offer of the fast path: the store's maps of this sweep's bed.
    require_existing_database(args.db);
    results::Store store(args.db, results::Store::Access::read_only);
    sweeper::add_design_map_offers(estimate, store, sweeper::load_sweep(args.file));
  }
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
  plan_app->add_option("--db", args->db,
                       "Offer the fast path: the stored design maps of a sweep's bed in this "
                       "results database that answer it, with their measured error");
  plan_app->add_option("--workers", args->workers,
                       "An optimisation's rungs' wall times on this many workers of one core "
                       "each, as --workers or Slurm's tasks at once would run them (default 1)")
      ->check(CLI::Range(1, 100000));
  plan_app->callback([args, &action] { action = [args] { return run(*args); }; });
}

}  // namespace granudamp::cli
