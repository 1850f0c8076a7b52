#pragma once
// The files through which the store's owner and its Slurm tasks talk (docs/cluster.md).
// Only the owner touches the store; a task reads its task file (and the checkpoint it
// resumes from) and writes its result file, its progress file, its checkpoints and (a
// settle task) a bed file, each atomically (a temporary file in the same directory, then
// rename), so that a reader on the shared file system sees a whole file or none.
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "engine/checkpoint.hpp"
#include "results/store.hpp"

namespace granudamp::sweeper::slurm {

// What one task does: run a job, or settle the bed that jobs with its settle key share.
struct TaskFile {
  enum class Kind { run, settle };
  Kind kind = Kind::run;
  std::int64_t job_id = 0;  // settle: a job that needs the bed (its scene is settled)
  std::string scene_json;   // canonical scene JSON
  std::string identity;     // the job's (results::JobRecord::identity), which its checkpoints carry
  std::string settle_key;   // "" if none
  int threads = 1;
  bool share_settled_beds = true;
  std::filesystem::path result_file;    // written when the task ends, success or error
  std::filesystem::path progress_file;  // the fraction done (0-1) as text, about once a second
  std::filesystem::path bed_file;       // the shared bed: read by run, written by settle
  // The task's checkpoints (engine/checkpoint.hpp; a settle task's are those of its job's
  // settling): resumed from if the file is there when the task starts, replaced every
  // checkpoint_interval_s of wall time and when the task is told to stop (SIGTERM at its
  // time limit, its warning signal SIGUSR1). "": none.
  std::filesystem::path checkpoint_file;
  double checkpoint_interval_s = 300;
};

void write_task_file(const std::filesystem::path& file, const TaskFile& task);
// Throws granudamp::Error naming the file and the field when it is not a task file. One
// without identity, checkpoint_file and checkpoint_interval_s (written before checkpoints)
// is read as a task without checkpoints.
TaskFile read_task_file(const std::filesystem::path& file);

// Runs the task where this process is (the `granudamp worker` subcommand) and writes its
// result file; true if it succeeded. A run whose bed file is not there settles its own
// bed. A settle task's result file says where its settling began ("resumed_at_step": 0, or
// the step of the checkpoint it resumed from). `stop` raised (a signal): the task writes a
// checkpoint, stops, and its result file says it stopped, so that the owner submits it
// again to resume. `checkpoint_written`, if given, is called after each checkpoint the task
// writes (as written, before the run goes on). Throws only when the result file cannot be
// written.
bool run_task(const TaskFile& task, const std::atomic<bool>* stop = nullptr,
              const std::function<void(const CheckpointInfo&)>& checkpoint_written = {});

// A task's result file as the owner reads it back: the job's output, the error, or that
// the task stopped to be run again.
struct TaskOutcome {
  std::optional<results::JobOutput> output;  // run tasks that succeeded
  std::string error;                         // "" unless it failed
  bool stopped = false;       // told to stop (a signal) before its end; its checkpoint is kept
  long checkpoint_step = -1;  // stopped: the step of the last checkpoint it wrote (-1 none)
};
// nullopt while there is no result file; throws granudamp::Error for a damaged one.
std::optional<TaskOutcome> read_outcome(const std::filesystem::path& result_file);

// `text` into `file` through a temporary file beside it and a rename.
void write_file_atomically(const std::filesystem::path& file, const std::string& text);
// The whole file; nullopt if it cannot be opened.
std::optional<std::string> read_file(const std::filesystem::path& file);

}  // namespace granudamp::sweeper::slurm
