#include "sweeper/scheduling/slurm_scheduler.hpp"

#include <regex.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "engine/checkpoint.hpp"
#include "engine/error.hpp"
#include "sweeper/scheduling/slurm_commands.hpp"
#include "sweeper/scheduling/slurm_spool.hpp"

namespace granudamp::sweeper {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using slurm::CommandOutput;
using slurm::run_command;
using slurm::TaskFile;

// Slurm refuses arrays above MaxArraySize (1001 by default): larger batches are split.
constexpr std::size_t kMaxArrayTasks = 1000;
// Jobs claimed and submitted in one round of the loop, so that following the running
// tasks is not held up by a long submission.
constexpr std::size_t kMaxClaimsPerRound = 4000;
constexpr std::size_t kIdsPerCommand = 200;  // job ids on one squeue or scancel line
constexpr std::size_t kLogTailBytes = 2000;  // of a lost task's log, in the job's error

// The spool directory's layout. Settle keys and job ids are hex and digits: safe names.
struct Spool {
  fs::path root;
  fs::path task_file(std::int64_t job) const { return root / "tasks" / job_name(job, ".json"); }
  fs::path result_file(std::int64_t job) const { return root / "results" / job_name(job, ".json"); }
  fs::path progress_file(std::int64_t job) const { return root / "progress" / job_name(job, ""); }
  fs::path checkpoint_file(std::int64_t job) const {
    return root / "checkpoints" / job_name(job, ".checkpoint");
  }
  fs::path settle_task_file(const std::string& key) const {
    return root / "tasks" / ("settle-" + key + ".json");
  }
  fs::path settle_result_file(const std::string& key) const {
    return root / "results" / ("settle-" + key + ".json");
  }
  fs::path settle_checkpoint_file(const std::string& key) const {
    return root / "checkpoints" / ("settle-" + key + ".checkpoint");
  }
  fs::path bed_file(const std::string& key) const { return root / "beds" / (key + ".bed"); }
  fs::path log_file(const std::string& task) const { return root / "logs" / (task + ".log"); }
  fs::path arrays() const { return root / "arrays"; }
  fs::path script() const { return root / "arrays" / "task.sh"; }

  static std::string job_name(std::int64_t job, const char* suffix) {
    return "job-" + std::to_string(job) + suffix;
  }
};

std::string shell_quoted(const std::string& word) {
  std::string quoted = "'";
  for (const char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

// squeue's end states (a task in any other state is still Slurm's to run).
bool is_end_state(const std::string& state) {
  static const std::set<std::string> ended = {
      "COMPLETED", "CANCELLED", "FAILED",        "TIMEOUT", "NODE_FAIL",   "PREEMPTED",
      "BOOT_FAIL", "DEADLINE",  "OUT_OF_MEMORY", "REVOKED", "SPECIAL_EXIT"};
  return ended.count(state) > 0;
}

std::string array_of(const std::string& task) {
  return task.substr(0, task.find('_'));
}

std::string joined(const std::vector<std::string>& words, std::size_t from, std::size_t to,
                   char separator) {
  std::string text;
  for (std::size_t i = from; i < to; ++i)
    text += (i > from ? std::string(1, separator) : "") + words[i];
  return text;
}

std::string trimmed(std::string text) {
  while (!text.empty() && std::isspace(static_cast<unsigned char>(text.back()))) text.pop_back();
  return text;
}

std::string log_tail(const fs::path& log) {
  const std::optional<std::string> text = slurm::read_file(log);
  if (!text || text->empty()) return "";
  const std::string tail =
      text->size() > kLogTailBytes ? "..." + text->substr(text->size() - kLogTailBytes) : *text;
  return "\n--- end of its log ---\n" + trimmed(tail);
}

void remove_quietly(const fs::path& file) {
  std::error_code ec;
  fs::remove(file, ec);
}

// A job this run follows: the task running it, and what it waits for.
struct Followed {
  std::string task;         // "ARRAY_INDEX"
  std::string settle_task;  // "" if none
  std::string settle_key;
  std::string identity;  // the job's, which its checkpoints must carry
  int attempt = 0;
  std::optional<fs::file_time_type> checkpoint_collected;  // the spool file's, when stored
  // A task resuming from a checkpoint: its job's weight in the work figures until its first
  // progress, which is the checkpoint's (work done before this run); then 0.
  double restorable_cpu_s = 0;
  double progress = 0;
  double reported_progress = -1;
  Clock::time_point renewed_at{};
  std::optional<Clock::time_point> ended_at;  // when squeue first showed it ended (or gone)
  std::string end_state;                      // squeue's word, "" if it was gone
};

class Owner {
 public:
  Owner(const SlurmSettings& slurm, SlurmRunStats& stats, const std::string& db_path,
        std::int64_t sweep_id, const RunSettings& settings)
      : slurm_(slurm),
        stats_(stats),
        store_(db_path),
        sweep_id_(sweep_id),
        settings_(settings),
        spool_{fs::absolute(slurm.spool_dir).lexically_normal()},
        lease_s_(std::max(settings.lease_s, 10 * slurm.poll_interval_s)) {}

  RunEnd run(const ProgressCallback& progress) {
    prepare_spool();
    adopt();
    at_start_ = store_.queue().sweep_state(sweep_id_);
    const Clock::time_point started = Clock::now();
    Clock::time_point reported{};
    for (;;) {
      if (settings_.stop != nullptr && settings_.stop->load()) {
        report(progress, started);
        return RunEnd::stopped;  // the tasks go on; the next run adopts them
      }
      if (sweep_id_ != 0 && store_.queue().sweep_cancelled(sweep_id_)) {
        cancel_all();
        report(progress, started);
        return RunEnd::cancelled;
      }
      follow();
      submit();
      if (progress && Clock::now() - reported >= kProgressInterval) {
        reported = Clock::now();
        report(progress, started);
      }
      if (!settings_.wait_for_work && followed_.empty()) {
        const results::SweepCounts c = store_.queue().counts(sweep_id_);
        if (c.queued == 0 && c.running == 0) break;
      }
      sleep_until_next_poll();
    }
    report(progress, started);
    return RunEnd::finished;
  }

 private:
  void prepare_spool() {
    for (const char* sub :
         {"tasks", "results", "progress", "beds", "logs", "arrays", "checkpoints"}) {
      std::error_code ec;
      fs::create_directories(spool_.root / sub, ec);
      if (ec) {
        throw std::runtime_error("cannot make the spool directory " + (spool_.root / sub).string() +
                                 ": " + ec.message());
      }
    }
    const std::string script =
        "#!/bin/sh\n"
        "# One task of a granudamp array: line SLURM_ARRAY_TASK_ID + 1 of the manifest ($1)\n"
        "# names its task file (docs/cluster.md).\n"
        "exec " +
        shell_quoted(slurm_.worker_command) +
        " worker --manifest \"$1\" --task \"$SLURM_ARRAY_TASK_ID\"\n";
    slurm::write_file_atomically(spool_.script(), script);
    fs::permissions(spool_.script(), fs::perms::owner_all | fs::perms::group_read |
                                         fs::perms::group_exec | fs::perms::others_read |
                                         fs::perms::others_exec);
  }

  // The running jobs of this sweep held by kSlurmWorker, id -> attempts.
  std::map<std::int64_t, int> running_jobs() {
    std::map<std::int64_t, int> running;
    const results::JobFilter filter{sweep_id_, results::JobStatus::running};
    for (std::int64_t after = 0;;) {
      const std::vector<results::JobRecord> page = store_.queue().jobs_after(filter, after, 1000);
      if (page.empty()) break;
      for (const results::JobRecord& job : page) {
        if (job.worker == kSlurmWorker) running[job.job_id] = job.attempts;
      }
      after = page.back().job_id;
    }
    return running;
  }

  // Takes over the tasks an earlier owner submitted (killed, or stopped); a job it held
  // but had not (as far as the store knows) submitted goes back to the queue. Before any
  // claim_job: that would requeue the jobs whose leases ran out while no owner renewed.
  void adopt() {
    std::map<std::int64_t, int> running = running_jobs();
    std::vector<results::JobRecord> jobs;
    for (const results::SlurmTask& row : store_.queue().slurm_tasks(sweep_id_, kSlurmWorker)) {
      const std::optional<results::JobRecord> job = store_.queue().job(row.job_id);
      if (!job || !store_.queue().renew_lease(row.job_id, kSlurmWorker, lease_s_, NAN)) continue;
      Followed f;
      f.task = row.task;
      f.settle_task = row.settle_task;
      f.settle_key = job->settle_key;
      f.identity = job->identity;
      f.attempt = row.attempt;
      f.renewed_at = Clock::now();
      followed_[row.job_id] = f;
      if (!row.settle_task.empty()) settling_.emplace(job->settle_key, row.settle_task);
      running.erase(row.job_id);
    }
    for (const auto& [job_id, attempts] : running) store_.queue().release_job(job_id, kSlurmWorker);
  }

  // Task -> squeue state for every task of the arrays this run follows; nullopt when
  // squeue itself failed (then nothing is concluded from it this round).
  std::optional<std::map<std::string, std::string>> task_states() {
    std::set<std::string> arrays;
    for (const auto& [job_id, f] : followed_) arrays.insert(array_of(f.task));
    for (const auto& [key, task] : settling_) arrays.insert(array_of(task));
    std::map<std::string, std::string> states;
    const std::vector<std::string> ids(arrays.begin(), arrays.end());
    for (std::size_t from = 0; from < ids.size(); from += kIdsPerCommand) {
      const std::size_t to = std::min(ids.size(), from + kIdsPerCommand);
      const CommandOutput out =
          run_command({"squeue", "--noheader", "--array", "--states=all", "--format=%i|%T",
                       "--jobs=" + joined(ids, from, to, ',')});
      // squeue answers "Invalid job id" when none of the ids is known any more.
      if (out.exit_code != 0 && out.output.find("Invalid job id") == std::string::npos) {
        return std::nullopt;
      }
      std::istringstream lines(out.output);
      for (std::string line; std::getline(lines, line);) {
        const std::size_t bar = line.find('|');
        if (bar == std::string::npos) continue;
        states[line.substr(0, bar)] = trimmed(line.substr(bar + 1));
      }
    }
    return states;
  }

  void follow() {
    // Jobs no longer running here: their sweep was cancelled (or a job was taken from
    // this owner); their tasks are of no use.
    const std::map<std::int64_t, int> running = running_jobs();
    std::vector<std::string> unwanted;
    for (auto it = followed_.begin(); it != followed_.end();) {
      if (running.count(it->first) > 0) {
        ++it;
        continue;
      }
      unwanted.push_back(it->second.task);
      forget_files(it->first);
      it = followed_.erase(it);
    }
    scancel(unwanted);

    // squeue first, the spool after: a task squeue shows ended has written its result
    // file by then, so it is found in this round (the grace is for slow file systems).
    const std::optional<std::map<std::string, std::string>> states = task_states();
    // Settle tasks before the jobs that wait for them: a stopped one's checkpoint is stored
    // while its job still runs here, before the job, lost with its settle task, is released.
    follow_settle_tasks(states);
    const std::set<std::int64_t> with_results = jobs_with_files("results", ".json");
    const std::set<std::int64_t> with_checkpoints = jobs_with_files("checkpoints", ".checkpoint");
    const auto now = Clock::now();
    for (auto it = followed_.begin(); it != followed_.end();) {
      const std::int64_t job_id = it->first;
      Followed& f = it->second;
      bool task_running = false;
      if (states) {
        const auto state = states->find(f.task);
        task_running = state != states->end() && state->second == "RUNNING";
        if (state == states->end() || is_end_state(state->second)) {
          if (!f.ended_at) {
            f.ended_at = now;
            f.end_state = state == states->end() ? "" : state->second;
          }
        } else {
          f.ended_at.reset();
        }
      }
      if (with_checkpoints.count(job_id) > 0) collect_checkpoint(job_id, f);
      if (with_results.count(job_id) > 0 && ingest(job_id, f)) {
        it = followed_.erase(it);
        continue;
      }
      if (f.ended_at && now - *f.ended_at >= std::chrono::duration<double>(slurm_.result_grace_s)) {
        lost(job_id, f);
        it = followed_.erase(it);
        continue;
      }
      renew(job_id, f, task_running, now);
      ++it;
    }
  }

  // Settle tasks: each one's latest checkpoint stored as it is written; one that ended
  // leaves its bed (if it wrote one) in the store too, for later runs here or on local
  // workers, or, stopped on a signal, its checkpoint for the settle task submitted again.
  void follow_settle_tasks(const std::optional<std::map<std::string, std::string>>& states) {
    for (auto it = settling_.begin(); it != settling_.end();) {
      const std::string& key = it->first;
      collect_settle_checkpoint(key, it->second);
      if (!states) {
        ++it;
        continue;
      }
      const auto state = states->find(it->second);
      if (state != states->end() && !is_end_state(state->second)) {
        ++it;
        continue;
      }
      if (const std::optional<std::string> blob = slurm::read_file(spool_.bed_file(key))) {
        store_.settled_beds().put(key, *blob);
        remove_quietly(spool_.settle_checkpoint_file(key));
      } else {
        std::optional<slurm::TaskOutcome> outcome;
        try {
          outcome = slurm::read_outcome(spool_.settle_result_file(key));
        } catch (const Error&) {
          // Its jobs say what is wrong with it as they are lost (lost()).
        }
        if (outcome && outcome->stopped) {
          std::fprintf(
              stderr, "granudamp: the bed %s: settle task %s ended %s, stopped on a signal %s\n",
              key.c_str(), it->second.c_str(),
              state == states->end() ? "(it left squeue)" : state->second.c_str(),
              outcome->checkpoint_step >= 0
                  ? ("with its checkpoint at step " + std::to_string(outcome->checkpoint_step))
                        .c_str()
                  : "without a checkpoint");
        }
      }
      settle_collected_.erase(key);
      it = settling_.erase(it);
    }
  }

  // Stores a settle task's latest checkpoint from the spool (when newer than the one
  // stored) as the checkpoint of the job its task file names, which the settling belongs
  // to: the store keeps one writer, and that job's settle task submitted again resumes
  // from it. One that fails its checks is left out, with a line.
  void collect_settle_checkpoint(const std::string& key, const std::string& task) {
    const fs::path file = spool_.settle_checkpoint_file(key);
    std::error_code ec;
    const fs::file_time_type written = fs::last_write_time(file, ec);
    if (ec || settle_collected_[key] == written) return;
    const std::optional<std::string> blob = slurm::read_file(file);
    if (!blob) return;
    settle_collected_[key] = written;
    try {
      const TaskFile settle = slurm::read_task_file(spool_.settle_task_file(key));
      const CheckpointInfo info = read_checkpoint_info(*blob, settle.identity);
      if (info.phase != "settle") throw Error(ErrorKind::failed, "", "it is not of settling");
      store_.checkpoints().put(settle.job_id, kSlurmWorker,
                               {*blob, info.phase, info.step, kSlurmWorker, 0});
    } catch (const Error& e) {
      std::fprintf(stderr,
                   "granudamp: the bed %s (settle task %s): the checkpoint %s is not kept: %s\n",
                   key.c_str(), task.c_str(), file.c_str(), e.what());
    }
  }

  // The jobs with a file "job-ID`extension`" in the spool's `sub` directory (results,
  // checkpoints): one directory listing, not a look per job.
  std::set<std::int64_t> jobs_with_files(const char* sub, const std::string& extension) const {
    std::set<std::int64_t> jobs;
    std::error_code ec;
    for (fs::directory_iterator it(spool_.root / sub, ec), end; !ec && it != end;
         it.increment(ec)) {
      const std::string name = it->path().filename().string();
      if (name.rfind("job-", 0) != 0 || it->path().extension() != extension) continue;
      const std::string digits = name.substr(4, name.size() - 4 - extension.size());
      if (digits.empty() || digits.size() > 18 ||
          digits.find_first_not_of("0123456789") != std::string::npos) {
        continue;
      }
      jobs.insert(std::stoll(digits));
    }
    return jobs;
  }

  // Stores the job's result file if there is one; true if the job is done with here.
  bool ingest(std::int64_t job_id, Followed& f) {
    const auto started = Clock::now();
    std::optional<slurm::TaskOutcome> outcome;
    try {
      outcome = slurm::read_outcome(spool_.result_file(job_id));
    } catch (const Error& e) {
      outcome = slurm::TaskOutcome{std::nullopt, e.what()};
    }
    if (!outcome) return false;
    if (outcome->stopped) {
      // Told to stop before its end (its time limit, preemption, the warning signal, a
      // scancel): its checkpoint is stored, and it is submitted again to resume from it,
      // once squeue shows the task ended and so says how.
      if (!f.ended_at) return false;
      remove_quietly(spool_.result_file(job_id));
      const std::string how =
          "Slurm task " + f.task + " ended " +
          (f.end_state.empty() ? std::string("(it left squeue)") : f.end_state) +
          (outcome->checkpoint_step >= 0
               ? ", stopped on a signal with its checkpoint at step " +
                     std::to_string(outcome->checkpoint_step)
               : std::string(", stopped on a signal without a checkpoint"));
      std::fprintf(stderr, "granudamp: job %lld: %s\n", static_cast<long long>(job_id),
                   how.c_str());
      run_again_or_fail(job_id, f, how + ",");
      return true;
    }
    bool stored = false;
    if (outcome->output) {
      stored = store_.queue().finish_job(job_id, kSlurmWorker, *outcome->output);
      remove_quietly(spool_.log_file(f.task));
    } else {
      stored = store_.queue().fail_job(job_id, kSlurmWorker,
                                       outcome->error + "\n(Slurm task " + f.task +
                                           "; its log: " + spool_.log_file(f.task).string() + ")");
    }
    if (stored) ++finished_here_;
    forget_files(job_id);
    ++stats_.results_ingested;
    stats_.ingest_s += std::chrono::duration<double>(Clock::now() - started).count();
    return true;
  }

  // Stores the task's latest checkpoint from the spool if it is newer than the one stored,
  // so that the store keeps one writer and a task submitted again resumes from it. One
  // that fails its checks (another identity, a damaged file) is left out, with a line.
  void collect_checkpoint(std::int64_t job_id, Followed& f) {
    const fs::path file = spool_.checkpoint_file(job_id);
    std::error_code ec;
    const fs::file_time_type written = fs::last_write_time(file, ec);
    if (ec || f.checkpoint_collected == written) return;
    const std::optional<std::string> blob = slurm::read_file(file);
    if (!blob) return;
    f.checkpoint_collected = written;
    try {
      const CheckpointInfo info = read_checkpoint_info(*blob, f.identity);
      store_.checkpoints().put(job_id, kSlurmWorker,
                               {*blob, info.phase, info.step, kSlurmWorker, 0});
    } catch (const Error& e) {
      std::fprintf(stderr, "granudamp: job %lld: the checkpoint %s is not kept: %s\n",
                   static_cast<long long>(job_id), file.c_str(), e.what());
    }
  }

  // A task that ended before the job's end: the job is submitted again (resuming from its
  // checkpoint, if it has one) until it has had max_attempts; then it fails with `how`.
  void run_again_or_fail(std::int64_t job_id, Followed& f, const std::string& how) {
    collect_checkpoint(job_id, f);
    if (f.attempt >= slurm_.max_attempts) {
      if (store_.queue().fail_job(job_id, kSlurmWorker,
                                  how + " after " + std::to_string(f.attempt) +
                                      " attempts (its log: " + spool_.log_file(f.task).string() +
                                      ")" + log_tail(spool_.log_file(f.task)))) {
        ++finished_here_;
      }
      forget_files(job_id);
      return;
    }
    store_.queue().release_job(job_id, kSlurmWorker);  // submitted again by the next claim
  }

  // The task ended without a result file.
  void lost(std::int64_t job_id, Followed& f) {
    std::string how = "Slurm task " + f.task + " ended " +
                      (f.end_state.empty() ? std::string("(it left squeue)") : f.end_state) +
                      " without a result";
    if (!f.settle_task.empty()) {
      std::optional<slurm::TaskOutcome> settle;
      try {
        settle = slurm::read_outcome(spool_.settle_result_file(f.settle_key));
      } catch (const Error& e) {
        settle = slurm::TaskOutcome{std::nullopt, e.what()};
      }
      if (settle && !settle->error.empty()) {
        if (store_.queue().fail_job(
                job_id, kSlurmWorker,
                "settling its bed (Slurm task " + f.settle_task + ") failed: " + settle->error +
                    "\n(its log: " + spool_.log_file(f.settle_task).string() + ")")) {
          ++finished_here_;
        }
        forget_files(job_id);
        return;
      }
      if (settle && settle->stopped) {
        how += " (its settle task " + f.settle_task + " stopped on a signal)";
        std::fprintf(stderr, "granudamp: job %lld: %s\n", static_cast<long long>(job_id),
                     how.c_str());
      }
    }
    run_again_or_fail(job_id, f, how);
  }

  // The job's lease, and its progress while its task runs.
  void renew(std::int64_t job_id, Followed& f, bool running, Clock::time_point now) {
    if (const std::optional<std::string> text =
            running ? slurm::read_file(spool_.progress_file(job_id)) : std::nullopt) {
      try {
        f.progress = std::clamp(std::stod(*text), 0.0, 1.0);
        restored_cpu_s_ += f.progress * f.restorable_cpu_s;
        f.restorable_cpu_s = 0;
      } catch (const std::exception&) {
        // A file being replaced reads as nothing useful: keep the last figure.
      }
    }
    const bool due = now - f.renewed_at >= std::chrono::duration<double>(settings_.renew_every_s);
    if (!due && f.progress == f.reported_progress) return;
    store_.queue().renew_lease(job_id, kSlurmWorker, lease_s_, f.progress);
    f.renewed_at = now;
    f.reported_progress = f.progress;
  }

  void forget_files(std::int64_t job_id) {
    remove_quietly(spool_.result_file(job_id));
    remove_quietly(spool_.progress_file(job_id));
    remove_quietly(spool_.task_file(job_id));
    remove_quietly(spool_.checkpoint_file(job_id));
  }

  void scancel(const std::vector<std::string>& tasks) {
    for (std::size_t from = 0; from < tasks.size(); from += kIdsPerCommand) {
      std::vector<std::string> argv = {"scancel"};
      argv.insert(argv.end(), tasks.begin() + static_cast<std::ptrdiff_t>(from),
                  tasks.begin() +
                      static_cast<std::ptrdiff_t>(std::min(tasks.size(), from + kIdsPerCommand)));
      run_command(argv);  // a task that has ended already is no error worth stopping for
    }
  }

  void cancel_all() {
    std::vector<std::string> tasks;
    for (const auto& [job_id, f] : followed_) {
      tasks.push_back(f.task);
      forget_files(job_id);
    }
    for (const auto& [key, task] : settling_) {
      tasks.push_back(task);
      remove_quietly(spool_.settle_checkpoint_file(key));
    }
    scancel(tasks);
    followed_.clear();
    settling_.clear();
    settle_collected_.clear();
  }

  // One array of task files; the array's id, or the sbatch error.
  struct Submitted {
    std::string array_id;
    std::string error;
  };
  Submitted sbatch(const std::vector<fs::path>& task_files, const std::string& dependency) {
    const fs::path manifest =
        spool_.arrays() / (std::to_string(getpid()) + "-" + std::to_string(++manifests_) + "-" +
                           std::to_string(std::chrono::duration_cast<std::chrono::milliseconds>(
                                              std::chrono::system_clock::now().time_since_epoch())
                                              .count()) +
                           ".tasks");
    std::string lines;
    for (const fs::path& file : task_files) lines += file.string() + "\n";
    slurm::write_file_atomically(manifest, lines);
    const int cap =
        slurm_.max_running_tasks > 0 ? slurm_.max_running_tasks : std::max(1, settings_.workers);
    const int cpus = slurm_.cpus_per_task > 0 ? slurm_.cpus_per_task : settings_.threads_per_job;
    std::vector<std::string> argv = {
        "sbatch",
        "--parsable",
        "--no-requeue",  // this owner counts the attempts and submits again
        "--job-name=granudamp",
        "--array=0-" + std::to_string(task_files.size() - 1) + "%" + std::to_string(cap),
        "--output=" + (spool_.root / "logs" / "%A_%a.log").string(),
        "--cpus-per-task=" + std::to_string(std::max(1, cpus))};
    if (!slurm_.partition.empty()) argv.push_back("--partition=" + slurm_.partition);
    if (!slurm_.account.empty()) argv.push_back("--account=" + slurm_.account);
    if (!slurm_.time_limit.empty()) argv.push_back("--time=" + slurm_.time_limit);
    if (!slurm_.memory.empty()) argv.push_back("--mem=" + slurm_.memory);
    // B: the batch shell, which is the worker (task.sh execs it): it checkpoints and stops.
    if (slurm_.warning_signal_s > 0)
      argv.push_back("--signal=B:USR1@" + std::to_string(slurm_.warning_signal_s));
    if (!dependency.empty()) {
      argv.push_back("--dependency=afterok:" + dependency);
      argv.push_back("--kill-on-invalid-dep=yes");  // a failed settle cancels its dependents
    }
    argv.insert(argv.end(), slurm_.extra_sbatch_args.begin(), slurm_.extra_sbatch_args.end());
    argv.push_back(spool_.script().string());
    argv.push_back(manifest.string());
    const CommandOutput out = run_command(argv);
    const std::string id = trimmed(out.output.substr(0, out.output.find(';')));
    if (out.exit_code != 0 || id.empty() ||
        id.find_first_not_of("0123456789") != std::string::npos) {
      remove_quietly(manifest);
      return {"",
              "sbatch failed (exit " + std::to_string(out.exit_code) + "): " + trimmed(out.output)};
    }
    ++stats_.arrays_submitted;
    stats_.tasks_submitted += static_cast<int>(task_files.size());
    return {id, ""};
  }

  // A job that could not be submitted: back to the queue, or failed once it has used its
  // attempts (a wrong partition fails every job after max_attempts rounds, not forever).
  void not_submitted(const results::JobRecord& job, const std::string& error) {
    forget_files(job.job_id);
    if (job.attempts >= slurm_.max_attempts) {
      if (store_.queue().fail_job(job.job_id, kSlurmWorker, error)) ++finished_here_;
    } else {
      store_.queue().release_job(job.job_id, kSlurmWorker);
      submit_failed_ = true;
    }
  }

  TaskFile task_for(const results::JobRecord& job, TaskFile::Kind kind) const {
    TaskFile t;
    t.kind = kind;
    t.job_id = job.job_id;
    t.scene_json = job.scene_json;
    t.identity = job.identity;
    t.settle_key = job.settle_key;
    t.threads = settings_.threads_per_job;
    t.share_settled_beds = settings_.share_settled_beds;
    if (kind == TaskFile::Kind::run) {
      t.result_file = spool_.result_file(job.job_id);
      t.progress_file = spool_.progress_file(job.job_id);
      t.checkpoint_file = spool_.checkpoint_file(job.job_id);
      t.checkpoint_interval_s = settings_.checkpoint_interval_s;
    } else {
      t.result_file = spool_.settle_result_file(job.settle_key);
      t.progress_file = spool_.root / "progress" / ("settle-" + job.settle_key);
      t.checkpoint_file = spool_.settle_checkpoint_file(job.settle_key);
      t.checkpoint_interval_s = settings_.checkpoint_interval_s;
    }
    if (!job.settle_key.empty()) t.bed_file = spool_.bed_file(job.settle_key);
    return t;
  }

  // Claims the queued jobs and submits them: first one settle task per settle key whose
  // bed is in neither the spool nor the store nor being settled, then the jobs as one
  // array per settle task they wait for (and one for those that wait for none).
  void submit() {
    if (settings_.stop != nullptr && settings_.stop->load()) return;
    if (submit_failed_ && Clock::now() - last_submit_ < std::chrono::seconds(1)) return;
    submit_failed_ = false;
    last_submit_ = Clock::now();
    std::vector<results::JobRecord> claimed;
    while (claimed.size() < kMaxClaimsPerRound) {
      std::optional<results::JobRecord> job =
          store_.queue().claim_job(kSlurmWorker, lease_s_, sweep_id_);
      if (!job) break;
      claimed.push_back(std::move(*job));
    }
    if (claimed.empty()) return;
    const auto started = Clock::now();

    std::map<std::string, const results::JobRecord*> new_settles;  // key -> a job needing it
    for (const results::JobRecord& job : claimed) {
      forget_files(job.job_id);  // nothing of an earlier attempt is read as this one's
      if (!settings_.share_settled_beds || job.settle_key.empty()) continue;
      const fs::path bed = spool_.bed_file(job.settle_key);
      if (fs::exists(bed) || settling_.count(job.settle_key) > 0) continue;
      if (const std::optional<std::string> blob = store_.settled_beds().find(job.settle_key)) {
        slurm::write_file_atomically(bed, *blob);
        continue;
      }
      // The job whose settling was stopped with a checkpoint settles the bed again, from
      // that checkpoint; otherwise the first job that needs it.
      const auto [at, added] = new_settles.emplace(job.settle_key, &job);
      if (!added && !settling_checkpoint(*at->second) && settling_checkpoint(job))
        at->second = &job;
    }
    std::map<std::string, std::string> settle_error;  // key -> why its settle task is not there
    std::vector<std::string> keys;
    std::vector<fs::path> settle_files;
    for (const auto& [key, job] : new_settles) {
      keys.push_back(key);
      settle_files.push_back(spool_.settle_task_file(key));
      remove_quietly(spool_.settle_result_file(key));
      slurm::write_task_file(settle_files.back(), task_for(*job, TaskFile::Kind::settle));
      if (std::optional<results::StoredCheckpoint> c = settling_checkpoint(*job)) {
        const fs::path file = spool_.settle_checkpoint_file(key);
        slurm::write_file_atomically(file, c->blob);
        std::error_code ec;
        settle_collected_[key] = fs::last_write_time(file, ec);  // stored already
      } else {
        remove_quietly(spool_.settle_checkpoint_file(key));  // another job's settling
      }
    }
    for (std::size_t from = 0; from < keys.size(); from += kMaxArrayTasks) {
      const std::size_t to = std::min(keys.size(), from + kMaxArrayTasks);
      const Submitted s = sbatch({settle_files.begin() + static_cast<std::ptrdiff_t>(from),
                                  settle_files.begin() + static_cast<std::ptrdiff_t>(to)},
                                 "");
      for (std::size_t i = from; i < to; ++i) {
        if (s.error.empty()) {
          settling_[keys[i]] = s.array_id + "_" + std::to_string(i - from);
        } else {
          settle_error[keys[i]] = s.error;
        }
      }
    }

    std::map<std::string, std::vector<const results::JobRecord*>> by_dependency;
    for (const results::JobRecord& job : claimed) {
      std::string dependency;
      if (settings_.share_settled_beds && !job.settle_key.empty()) {
        if (const auto error = settle_error.find(job.settle_key); error != settle_error.end()) {
          not_submitted(job, error->second);
          continue;
        }
        if (const auto task = settling_.find(job.settle_key); task != settling_.end()) {
          dependency = task->second;
        }
      }
      by_dependency[dependency].push_back(&job);
    }
    for (const auto& [dependency, jobs] : by_dependency) {
      for (std::size_t from = 0; from < jobs.size(); from += kMaxArrayTasks) {
        const std::size_t to = std::min(jobs.size(), from + kMaxArrayTasks);
        std::vector<fs::path> files;
        std::set<std::int64_t> resuming;  // jobs whose task starts from a checkpoint
        for (std::size_t i = from; i < to; ++i) {
          const std::int64_t job_id = jobs[i]->job_id;
          files.push_back(spool_.task_file(job_id));
          slurm::write_task_file(files.back(), task_for(*jobs[i], TaskFile::Kind::run));
          // A job run before (its task timed out, was preempted or lost) resumes from its
          // latest checkpoint, which the store has from the spool; one of settling a shared
          // bed is its settle task's, not the run's (which takes the bed from the spool).
          std::optional<results::StoredCheckpoint> c = store_.checkpoints().find(job_id);
          if (c && !(c->phase == "settle" && shares_a_bed(*jobs[i]))) {
            slurm::write_file_atomically(spool_.checkpoint_file(job_id), c->blob);
            resuming.insert(job_id);
          }
        }
        const Submitted s = sbatch(files, dependency);
        std::vector<results::SlurmTask> rows;
        const double now_unix_s =
            std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
                .count();
        for (std::size_t i = from; i < to; ++i) {
          const results::JobRecord& job = *jobs[i];
          if (!s.error.empty()) {
            not_submitted(job, s.error);
            continue;
          }
          Followed f;
          f.task = s.array_id + "_" + std::to_string(i - from);
          f.settle_task = dependency;
          f.settle_key = job.settle_key;
          f.identity = job.identity;
          f.attempt = job.attempts;
          f.renewed_at = Clock::now();
          if (resuming.count(job.job_id) > 0)
            f.restorable_cpu_s = store_.queue().job_work_cpu_s(job.job_id, sweep_id_);
          rows.push_back({job.job_id, f.task, dependency, job.attempts, now_unix_s});
          followed_[job.job_id] = f;
        }
        store_.queue().put_slurm_tasks(rows);  // at once: a restarted owner must find these tasks
      }
    }
    stats_.submit_s += std::chrono::duration<double>(Clock::now() - started).count();
  }

  // The job's stored checkpoint if it is one of settling its shared bed (a settle task
  // of it stopped): what its settle task, submitted again, resumes from.
  std::optional<results::StoredCheckpoint> settling_checkpoint(const results::JobRecord& job) {
    if (!shares_a_bed(job)) return std::nullopt;
    const std::optional<results::StoredCheckpoint> described =
        store_.checkpoints().describe(job.job_id);
    if (!described || described->phase != "settle") return std::nullopt;
    return store_.checkpoints().find(job.job_id);
  }

  // Whether the job takes its bed from a settle task (and settles none of its own).
  bool shares_a_bed(const results::JobRecord& job) const {
    return settings_.share_settled_beds && !job.settle_key.empty();
  }

  void sleep_until_next_poll() {
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(slurm_.poll_interval_s));
    while (Clock::now() < until) {
      if (settings_.stop != nullptr && settings_.stop->load()) return;
      const Clock::duration left = until - Clock::now();
      std::this_thread::sleep_for(std::min<Clock::duration>(std::chrono::milliseconds(50), left));
    }
  }

  void report(const ProgressCallback& progress, Clock::time_point started) {
    if (!progress) return;
    SweepProgress p;
    const results::SweepState state = store_.queue().sweep_state(sweep_id_);
    p.counts = state.counts;
    p.finished_here = finished_here_;
    p.elapsed_s = std::chrono::duration<double>(Clock::now() - started).count();
    // The work done since this run started, in predicted CPU seconds (the running tasks'
    // progress as their spooled reports stored it), at this run's rate; what resumed tasks
    // restored from their checkpoints is not this run's work.
    p.eta_s =
        time_left_s(p.elapsed_s, state.done_cpu_s() - at_start_.done_cpu_s() - restored_cpu_s_,
                    state.left_cpu_s);
    progress(p);
  }

  const SlurmSettings& slurm_;
  SlurmRunStats& stats_;
  results::Store store_;
  std::int64_t sweep_id_;
  const RunSettings& settings_;
  Spool spool_;
  double lease_s_;
  std::map<std::int64_t, Followed> followed_;
  std::map<std::string, std::string> settling_;  // settle key -> its task, while it runs
  // Settle key -> the write time of its spool checkpoint when it was stored.
  std::map<std::string, std::optional<fs::file_time_type>> settle_collected_;
  int finished_here_ = 0;
  results::SweepState at_start_;  // the sweep when this run began (for the time left)
  int manifests_ = 0;
  double restored_cpu_s_ = 0;  // work resumed tasks restored (Followed::restorable_cpu_s)
  bool submit_failed_ = false;
  Clock::time_point last_submit_{};
};

// Whole-text match against a POSIX extended regular expression. libc's regex rather than
// std::regex: GCC 12's <regex> trips -Wmaybe-uninitialized in the sanitizer build.
bool matches(const std::string& text, const char* pattern) {
  regex_t compiled;
  const std::string anchored = std::string("^(") + pattern + ")$";
  if (regcomp(&compiled, anchored.c_str(), REG_EXTENDED | REG_NOSUB) != 0) {
    throw std::logic_error(std::string("bad pattern ") + pattern);
  }
  const bool matched = regexec(&compiled, text.c_str(), 0, nullptr, 0) == 0;
  regfree(&compiled);
  return matched;
}

}  // namespace

void check_slurm_settings(const SlurmSettings& s) {
  const auto refuse = [](const std::string& option, const std::string& accepted) {
    throw Error(ErrorKind::refused, "", option, accepted);
  };
  if (s.spool_dir.empty()) refuse("--spool is not given", "a directory the nodes share");
  if (s.worker_command.empty() || access(s.worker_command.c_str(), X_OK) != 0) {
    refuse("--slurm-worker \"" + s.worker_command + "\" is not an executable file",
           "the granudamp the nodes run");
  }
  if (!s.time_limit.empty() &&
      !matches(s.time_limit,
               "UNLIMITED|INFINITE|[0-9]+(:[0-9]{1,2}){0,2}|[0-9]+-[0-9]{1,2}(:[0-9]{1,2}){0,2}")) {
    refuse("--time-limit \"" + s.time_limit + "\" is not a time limit",
           "MINUTES, MM:SS, HH:MM:SS, DAYS-HH, DAYS-HH:MM or DAYS-HH:MM:SS (sbatch --time)");
  }
  if (!s.memory.empty() && !matches(s.memory, "[0-9]+[KMGT]?")) {
    refuse("--mem \"" + s.memory + "\" is not an amount of memory",
           "a number of megabytes, or one with a unit K, M, G or T (sbatch --mem), e.g. 2G");
  }
  const auto is = [](const char* option, auto value) {
    std::ostringstream text;
    text << option << " is " << value;
    return text.str();
  };
  if (s.cpus_per_task < 0) refuse(is("--cpus-per-task", s.cpus_per_task), "1 or more");
  if (s.max_attempts < 1) refuse(is("--max-attempts", s.max_attempts), "1 or more");
  if (s.max_running_tasks < 0) refuse(is("--workers", s.max_running_tasks), "1 or more");
  if (s.warning_signal_s < 0 || s.warning_signal_s > 65535) {
    refuse(is("--warning-signal-s", s.warning_signal_s), "0 (none) to 65535 seconds");
  }
  if (!(s.poll_interval_s > 0 && s.poll_interval_s <= 3600)) {
    refuse(is("--poll-s", s.poll_interval_s), "more than 0 and at most 3600 seconds");
  }
  if (!(s.result_grace_s >= 0 && s.result_grace_s <= 3600)) {
    refuse(is("--result-grace-s", s.result_grace_s), "0 to 3600 seconds");
  }
}

SlurmScheduler::SlurmScheduler(SlurmSettings settings) : settings_(std::move(settings)) {
  check_slurm_settings(settings_);
}

RunEnd SlurmScheduler::run(const std::string& db_path, std::int64_t sweep_id,
                           const RunSettings& settings, const ProgressCallback& progress) {
  Owner owner(settings_, stats_, db_path, sweep_id, settings);
  return owner.run(progress);
}

}  // namespace granudamp::sweeper
