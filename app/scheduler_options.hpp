#pragma once
// --scheduler local|slurm and the Slurm settings, shared by sweep, optimise and serve
// (docs/cluster.md).
#include <CLI/CLI.hpp>
#include <memory>
#include <string>

#include "sweeper/scheduling/scheduler.hpp"
#include "sweeper/scheduling/slurm_scheduler.hpp"

namespace granudamp::cli {

struct SchedulerOptions {
  std::string scheduler = "local";
  sweeper::SlurmSettings slurm;
  bool slurm_chosen() const { return scheduler == "slurm"; }
};

// Adds the options to `app` (the Slurm ones in a group of their own).
void add_scheduler_options(CLI::App& app, SchedulerOptions& options);

// The scheduler the options name. The Slurm worker defaults to this executable. Throws
// BadInput naming the option for a wrong setting.
std::unique_ptr<sweeper::Scheduler> make_scheduler(SchedulerOptions options);

// --checkpoint-interval-s (sweeper::RunSettings::checkpoint_interval_s), as sweep and serve
// take it.
void add_checkpoint_interval_option(CLI::App& app, double& interval_s);

// The tasks of one array that run at once (%N) when --workers is not given.
inline constexpr int kDefaultSlurmTasksAtOnce = 64;

}  // namespace granudamp::cli
