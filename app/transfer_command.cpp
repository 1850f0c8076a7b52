// granudamp export --db FILE [--sweep ID] [--out FILE]
// granudamp import --db FILE EXPORT
//
// Moves sweeps between stores as a portable file of JSON lines (gzip for a name ending in
// .gz; docs/results.md "Export and import"). Imported jobs keep their identity, so a later
// sweep in the receiving store reuses them as if they had been computed there.
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "commands.hpp"
#include "results/error.hpp"
#include "results/store.hpp"
#include "sweeper/sweeps/transfer.hpp"

namespace granudamp::cli {
namespace {

struct TransferArguments {
  std::string db;
  std::int64_t sweep_id = 0;
  std::string file;  // export: --out ("-": standard output); import: the file to read
};

int run_export(const TransferArguments& args) {
  require_existing_database(args.db);
  results::Store store(args.db);
  sweeper::ExportSummary summary;
  try {
    summary = sweeper::export_sweeps(store, args.sweep_id, args.file);
  } catch (const results::StoreError&) {
    throw;  // the store's own failure: exit 3 (main.cpp), not the input's
  } catch (const Error& e) {
    // The file named by --out cannot be written (failed, exit 1), or no such sweep
    // (refused, exit 2): what did not happen, then the cause's fields as they are.
    const std::string to = args.file == "-" ? "standard output" : args.file;
    throw with_cause(
        e, "", "the export to " + to + (e.kind() == ErrorKind::failed ? " failed" : " is refused"),
        "");
  }
  std::cerr << "exported " << summary.sweeps << " sweep(s), " << summary.jobs << " job(s), "
            << summary.results << " result(s), " << summary.maps << " design map(s)"
            << (args.file == "-" ? "" : " to " + args.file)
            << "\n";
  return kExitOk;
}

int run_import(const TransferArguments& args) {
  if (!std::filesystem::is_regular_file(args.file)) {
    throw BadInput(args.file + ": no such file", "a file `granudamp export` wrote");
  }
  try {
    // Checked in full before the store is opened: a refused file leaves no new database.
    const sweeper::ExportContents contents = sweeper::read_export(args.file);
    results::Store store(args.db);
    const sweeper::ImportSummary summary = sweeper::import_sweeps(store, contents);
    std::cout << "imported " << summary.sweeps << " sweep(s), " << summary.jobs
              << " job(s): " << summary.results_written << " result(s) stored, "
              << summary.already_there << " already in the store, " << summary.left_queued
              << " left queued; " << summary.maps_written << " design map(s) stored, "
              << summary.maps_already_there << " already in the store\n";
  } catch (const sweeper::ImportRefused& e) {
    std::vector<ErrorField> fields = e.fields();
    fields.front().message = "import refused: " + fields.front().message;
    throw BadInput(Error(e.kind(), std::move(fields)));
  }
  return std::cout.flush() ? kExitOk : kExitFailed;
}

}  // namespace

void add_transfer_commands(CLI::App& app, Action& action) {
  auto out = std::make_shared<TransferArguments>();
  out->file = "-";
  CLI::App* export_app =
      app.add_subcommand("export", "Write sweeps of a database to a portable file (JSON lines)");
  export_app->add_option("--db", out->db,
                         "Results database (default: $GRANUDAMP_DB, else granudamp.sqlite)");
  export_app->add_option("--sweep", out->sweep_id, "Only this sweep (default: all)")
      ->check(CLI::PositiveNumber);
  export_app->add_option("--out", out->file,
                         "The file to write; gzip if it ends in .gz (default: standard output)");
  export_app->callback([out, &action] {
    if (out->db.empty()) out->db = default_database();
    action = [out] { return run_export(*out); };
  });

  auto in = std::make_shared<TransferArguments>();
  CLI::App* import_app =
      app.add_subcommand("import", "Load sweeps from a file `granudamp export` wrote");
  import_app->add_option("--db", in->db,
                         "Results database (default: $GRANUDAMP_DB, else granudamp.sqlite)");
  import_app->add_option("file", in->file, "The export file (plain or .gz)")->required();
  import_app->callback([in, &action] {
    if (in->db.empty()) in->db = default_database();
    action = [in] { return run_import(*in); };
  });
}

}  // namespace granudamp::cli
