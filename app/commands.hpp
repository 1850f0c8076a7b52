#pragma once
// The granudamp subcommands. Each lives in its own file (run_command.cpp, later
// sweep_command.cpp, ...) and adds itself to the app; main.cpp lists them and turns what
// an action throws into the process exit code.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>

#include "engine/error.hpp"

namespace granudamp::cli {

// Exit codes of every subcommand. A cancelled run exits with 128 + the signal number.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;    // the simulation (or writing its results) failed
inline constexpr int kExitBadInput = 2;  // the scene, an override or an argument is wrong
// The results store failed: it cannot be opened or written (a full disk, a read-only
// file, a corrupted or newer store). Nothing stored before the failure is lost.
inline constexpr int kExitStore = 3;

// Thrown by an action for input that is wrong even where the underlying error carries
// no scene pointer (malformed JSON, an unreadable file, an output directory, an option):
// an Error like any other, its message and what is accepted kept apart, rendered once.
class BadInput : public Error {
 public:
  explicit BadInput(const std::string& message, std::string accepted = "")
      : Error(ErrorKind::refused, "", message, std::move(accepted)) {}
  // An Error from below, refused as the command's input: its fields as they are.
  explicit BadInput(const Error& e) : Error(e) {}
};

// What a parsed subcommand will do; returns the exit code.
using Action = std::function<int()>;

// Adds `run SCENE.json [--set PATH=VALUE]... [--out DIR] [--threads N] [--vtk DIR]`; when
// it is the subcommand given, sets `action`.
void add_run_command(CLI::App& app, Action& action);
// `sweep SWEEP.json [--db FILE] [--workers N] [--threads-per-job N]` (sweep_command.cpp).
void add_sweep_command(CLI::App& app, Action& action);
// `optimise OPT.json [--db FILE] [--workers N] [--threads-per-job N] [--format text|json]`
// (optimise_command.cpp).
void add_optimise_command(CLI::App& app, Action& action);
// `results [--db FILE] [--sweep ID] [--format table|csv|json]` (results_command.cpp).
void add_results_command(CLI::App& app, Action& action);
// `serve [--db FILE] [--host H] [--port P] [--workers N] [--token T]` (serve_command.cpp).
void add_serve_command(CLI::App& app, Action& action);
// `worker TASK_FILE | --manifest FILE --task N`: one Slurm array task (worker_command.cpp).
void add_worker_command(CLI::App& app, Action& action);
// `export [--db FILE] [--sweep ID] [--out FILE]` and `import [--db FILE] EXPORT`
// (transfer_command.cpp).
void add_transfer_commands(CLI::App& app, Action& action);
// `plan SCENE|SWEEP|OPTIMISATION [--format text|json] [--allow-bed-changes]` (plan_command.cpp).
void add_plan_command(CLI::App& app, Action& action);
// `characterise SCENE --frequencies .. --accelerations .. [--db FILE] [--out MAP.json]` and
// `predict SCENE --map MAP.json` / `predict --db FILE --map ID --scene SCENE`
// (design_curve_commands.cpp, docs/design-curves.md).
void add_design_curve_commands(CLI::App& app, Action& action);
// Throws BadInput naming --db unless `db` is an existing file (results_command.cpp): the
// commands that read a store must not create an empty one.
void require_existing_database(const std::string& db);
// The database of `sweep` and `results` without --db: $GRANUDAMP_DB, else granudamp.sqlite.
std::string default_database();

}  // namespace granudamp::cli
