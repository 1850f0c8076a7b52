// granudamp worker TASK_FILE
// granudamp worker --manifest FILE --task N
//
// One Slurm array task (docs/cluster.md): runs the task file (the Nth line of the manifest
// names it, counting from 0) and writes its result file atomically. Touches no database:
// the process that submitted the task stores the result. SIGTERM (Slurm's at a time limit,
// preemption or scancel) and SIGUSR1 (the warning of sbatch --signal): the run writes its
// checkpoint to the spool, stops, and its result file says so; the owner submits it again
// and the next task resumes from the checkpoint. Exit 0 when the task succeeded, 1 when it
// failed (its error is in the result file), 2 for a wrong argument or task file, 128 + the
// signal when it stopped on one.
//
// For tests, GRANUDAMP_WORKER_PAUSE_FILE pauses a worker at a step it has reached
// (sweeper::pause_after_checkpoint, sweeper/scheduling/job_runner.hpp).
#include <fcntl.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "cancel_on_signal.hpp"
#include "commands.hpp"
#include "engine/error.hpp"
#include "sweeper/scheduling/job_runner.hpp"
#include "sweeper/scheduling/slurm_spool.hpp"

namespace granudamp::cli {
namespace {

struct WorkerArguments {
  std::string task_file;
  std::string manifest;
  int task = -1;
};

std::string task_file_of(const WorkerArguments& args) {
  if (args.manifest.empty()) return args.task_file;
  std::ifstream in(args.manifest);
  if (!in) throw BadInput("--manifest: cannot read " + args.manifest);
  std::string line;
  for (int i = 0; i <= args.task; ++i) {
    if (!std::getline(in, line)) {
      throw BadInput("--task " + std::to_string(args.task) + ": the manifest " + args.manifest +
                     " has only " + std::to_string(i) + " tasks");
    }
  }
  return line;
}

int work(const WorkerArguments& args) {
  const std::string file = task_file_of(args);
  sweeper::slurm::TaskFile task;
  try {
    task = sweeper::slurm::read_task_file(file);
  } catch (const Error& e) {
    throw BadInput(e);
  }
  std::fprintf(stderr, "granudamp worker: %s of job %lld (%s)\n",
               task.kind == sweeper::slurm::TaskFile::Kind::run ? "running" : "settling the bed",
               static_cast<long long>(task.job_id), file.c_str());
  const CancelOnSignal signals({SIGUSR1});
  const bool ok = sweeper::slurm::run_task(task, signals.flag(), sweeper::pause_after_checkpoint());
  const int signal = CancelOnSignal::signal_received();
  if (!ok && signal != 0) {
    const std::optional<sweeper::slurm::TaskOutcome> outcome =
        sweeper::slurm::read_outcome(task.result_file);
    const long step = outcome ? outcome->checkpoint_step : -1;
    std::fprintf(
        stderr,
        "granudamp worker: %sjob %lld stopped on signal %d %s; its owner submits it again\n",
        task.kind == sweeper::slurm::TaskFile::Kind::settle ? "settling the bed of " : "",
        static_cast<long long>(task.job_id), signal,
        step >= 0 ? ("with its checkpoint at step " + std::to_string(step) + " in " +
                     task.checkpoint_file.string())
                        .c_str()
                  : "without a checkpoint");
    return 128 + signal;
  }
  std::fprintf(stderr, "granudamp worker: job %lld %s; result in %s\n",
               static_cast<long long>(task.job_id), ok ? "succeeded" : "failed",
               task.result_file.c_str());
  return ok ? kExitOk : kExitFailed;
}

}  // namespace

void add_worker_command(CLI::App& app, Action& action) {
  auto args = std::make_shared<WorkerArguments>();
  CLI::App* sub = app.add_subcommand(
      "worker", "Run one task file of a Slurm array (what --scheduler slurm submits)");
  sub->add_option("task_file", args->task_file, "Task file to run");
  sub->add_option("--manifest", args->manifest, "Manifest of an array: one task file a line");
  sub->add_option("--task", args->task, "Line of the manifest (SLURM_ARRAY_TASK_ID), from 0")
      ->check(CLI::NonNegativeNumber);
  sub->callback([args, &action] {
    if (args->manifest.empty() == args->task_file.empty()) {
      throw CLI::ValidationError("worker", "give a task file or --manifest with --task");
    }
    if (!args->manifest.empty() && args->task < 0) {
      throw CLI::ValidationError("--task", "--manifest needs --task N");
    }
    action = [args] { return work(*args); };
  });
}

}  // namespace granudamp::cli
