#include "scheduler_options.hpp"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

#include "commands.hpp"

namespace granudamp::cli {

void add_scheduler_options(CLI::App& app, SchedulerOptions& options) {
  app.add_option("--scheduler", options.scheduler,
                 "Where jobs run: local (worker threads here, the default) or slurm (one Slurm "
                 "array task per job; docs/cluster.md)")
      ->check(CLI::IsMember({"local", "slurm"}));
  const std::string group = "Slurm (with --scheduler slurm)";
  sweeper::SlurmSettings& s = options.slurm;
  if (const char* env = std::getenv("GRANUDAMP_SPOOL"); env != nullptr && *env != '\0') {
    s.spool_dir = env;
  }
  app.add_option("--spool", s.spool_dir,
                 "Directory on a file system the nodes share, for task and result files "
                 "(default: $GRANUDAMP_SPOOL, else ./granudamp-spool)")
      ->group(group);
  app.add_option("--partition", s.partition, "sbatch --partition (default: the cluster's)")
      ->group(group);
  app.add_option("--account", s.account, "sbatch --account (default: yours)")->group(group);
  app.add_option("--time-limit", s.time_limit,
                 "sbatch --time of each task, e.g. 30 (minutes) or 2:00:00 (default: the "
                 "partition's)")
      ->group(group);
  app.add_option("--cpus-per-task", s.cpus_per_task,
                 "sbatch --cpus-per-task (default: --threads-per-job)")
      ->check(CLI::Range(1, 1 << 12))
      ->group(group);
  app.add_option("--mem", s.memory, "sbatch --mem of each task, e.g. 2G (default: the cluster's)")
      ->group(group);
  app.add_option(
         "--sbatch-arg", s.extra_sbatch_args,
         "One more sbatch argument, as given (repeat for more), e.g. --sbatch-arg=--qos=long")
      ->allow_extra_args(false)
      ->group(group);
  app.add_option("--max-attempts", s.max_attempts,
                 "Tasks a job gets (timed out, preempted, killed) before it fails")
      ->capture_default_str()
      ->check(CLI::Range(1, 100))
      ->group(group);
  app.add_option("--warning-signal-s", s.warning_signal_s,
                 "Seconds before a task's time limit at which Slurm sends it SIGUSR1 (sbatch "
                 "--signal=B:USR1@S): the task writes its checkpoint, stops and is submitted "
                 "again (0: none; a task also checkpoints on its time limit's SIGTERM)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65535))
      ->group(group);
  app.add_option("--poll-s", s.poll_interval_s, "Seconds between looks at squeue and the spool")
      ->capture_default_str()
      ->check(CLI::Range(0.05, 3600.0))
      ->group(group);
  app.add_option("--result-grace-s", s.result_grace_s,
                 "Seconds a task that ended may take to show its result file on the shared file "
                 "system before it counts as lost")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0))
      ->group(group);
  app.add_option("--slurm-worker", s.worker_command,
                 "The granudamp the nodes run (default: this executable)")
      ->group(group);
}

void add_checkpoint_interval_option(CLI::App& app, double& interval_s) {
  app.add_option("--checkpoint-interval-s", interval_s,
                 "Wall time between two checkpoints of a running job (and one on SIGINT or "
                 "SIGTERM); a job claimed again resumes from its latest (0: every 256 steps)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1e9));
}

std::unique_ptr<sweeper::Scheduler> make_scheduler(SchedulerOptions options) {
  if (!options.slurm_chosen()) return std::make_unique<sweeper::LocalScheduler>();
  if (options.slurm.worker_command.empty()) {
    std::error_code ec;
    options.slurm.worker_command = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  }
  try {
    return std::make_unique<sweeper::SlurmScheduler>(options.slurm);
  } catch (const Error& e) {
    throw BadInput(e);
  }
}

}  // namespace granudamp::cli
