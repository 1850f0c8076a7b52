// granudamp: the command-line face of the engine. Subcommands live in their own files
// (commands.hpp); this file only parses and maps failures to exit codes.
#include <csignal>
#include <cstdio>
#include <exception>
#include <string>

#include "cancel_on_signal.hpp"
#include "commands.hpp"
#include "engine/error.hpp"
#include "engine/scene.hpp"
#include "engine/simulate.hpp"
#include "results/error.hpp"

namespace {

using namespace granudamp;

int report(const char* what, int exit_code) {
  std::fprintf(stderr, "granudamp: error: %s\n", what);
  return exit_code;
}

// The exit code of an Error, from its kind: whether the input was at fault, not whether
// the error happens to carry a pointer (a scene that is a JSON array has none).
int exit_code_of(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::failed:
      return cli::kExitFailed;
    case ErrorKind::refused:
    case ErrorKind::invalid_document:
    case ErrorKind::unknown_path:
    case ErrorKind::too_many_jobs:
      break;
  }
  return cli::kExitBadInput;
}

// Runs the action; an exception becomes a message on stderr and an exit code.
int run_action(const cli::Action& action) {
  try {
    return action();
  } catch (const cli::BadInput& e) {
    return report(e.what(), cli::kExitBadInput);
  } catch (const Cancelled&) {
    const int signal = cli::CancelOnSignal::signal_received();
    std::fprintf(stderr, "granudamp: cancelled%s\n",
                 signal == SIGINT    ? " (SIGINT)"
                 : signal == SIGTERM ? " (SIGTERM)"
                                     : "");
    return signal != 0 ? 128 + signal : cli::kExitFailed;
  } catch (const results::StoreError& e) {
    return report(e.what(), cli::kExitStore);
  } catch (const Error& e) {
    return report(e.what(), exit_code_of(e.kind()));
  } catch (const std::exception& e) {
    return report(e.what(), cli::kExitFailed);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"granudamp: DEM simulation of granule-filled railway traction rods"};
  app.set_version_flag("--version", std::string(kEngineVersion), "Print the engine version");
  app.require_subcommand(1);

  cli::Action action;
  cli::add_run_command(app, action);
  cli::add_sweep_command(app, action);
  cli::add_optimise_command(app, action);
  cli::add_results_command(app, action);
  cli::add_serve_command(app, action);
  cli::add_worker_command(app, action);
  cli::add_transfer_commands(app, action);
  cli::add_plan_command(app, action);
  cli::add_design_curve_commands(app, action);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);  // prints help, the version or the error
    return code == 0 ? cli::kExitOk : cli::kExitBadInput;
  }
  return run_action(action);
}
