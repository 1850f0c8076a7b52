// granudamp results [--db FILE] [--sweep ID] [--format table|csv|json]
//
// Prints the results table (the database's results_view, one row per job) of one sweep or
// of all: aligned for reading, CSV for a spreadsheet, or one JSON array of row objects.
// The aligned form of one sweep over frequency ends with its band peaks (band_peaks.hpp).
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "commands.hpp"
#include "results/store.hpp"
#include "sweeper/sweeps/band_peaks.hpp"
#include "sweeper/sweeps/result_tables.hpp"

namespace granudamp::cli {
namespace {

struct ResultsArguments {
  std::string db;
  std::int64_t sweep_id = 0;
  std::string format = "table";
};

int run(const ResultsArguments& args) {
  require_existing_database(args.db);
  // Read-only: printing results writes nothing, so it works on a store someone else
  // owns or on a read-only disk.
  results::Store store(args.db, results::Store::Access::read_only);
  const sweeper::Table table = store.results().results_table(args.sweep_id);
  if (args.format == "csv") {
    std::cout << sweeper::to_csv(table);
  } else if (args.format == "json") {
    std::cout << sweeper::to_json(table).dump(2) << "\n";
  } else {
    std::cout << sweeper::to_text(table);
    if (args.sweep_id != 0)
      std::cout << sweeper::band_peaks_text(sweeper::band_peaks(store, args.sweep_id));
  }
  return std::cout.flush() ? kExitOk : kExitFailed;
}

}  // namespace

void require_existing_database(const std::string& db) {
  // Opening a Store creates the file; asking for results of a file that is not there is
  // a mistake to report, not an empty database to make.
  if (!std::filesystem::is_regular_file(db)) {
    throw BadInput("--db " + db + ": no such database",
                   "a file `granudamp sweep` wrote; GRANUDAMP_DB or --db names it");
  }
}

void add_results_command(CLI::App& app, Action& action) {
  auto args = std::make_shared<ResultsArguments>();
  CLI::App* results_app =
      app.add_subcommand("results", "Print the results of the sweeps in a database");
  results_app->add_option("--db", args->db,
                          "Results database (default: $GRANUDAMP_DB, else granudamp.sqlite)");
  results_app->add_option("--sweep", args->sweep_id, "Only this sweep (default: all)")
      ->check(CLI::PositiveNumber);
  results_app->add_option("--format", args->format, "table, csv or json (default table)")
      ->check(CLI::IsMember({"table", "csv", "json"}));
  results_app->callback([args, &action] {
    if (args->db.empty()) args->db = default_database();
    action = [args] { return run(*args); };
  });
}

}  // namespace granudamp::cli
