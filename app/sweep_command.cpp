// granudamp sweep SWEEP.json [--db FILE] [--workers N] [--threads-per-job N]
//                            [--checkpoint-interval-s S] [--no-settle-sharing]
//                            [--scheduler local|slurm ...]
//
// Checks and expands the sweep (refused before anything is queued if anything is wrong),
// queues it in the database, or finds it there (the same name and description: resume,
// finished jobs kept), runs the jobs on a pool of workers in this process (or, with
// --scheduler slurm, as Slurm array tasks: docs/cluster.md) with a progress
// line on stderr, and prints the results table and how to query the database.
// SIGINT/SIGTERM: the running jobs write a checkpoint, stop and go back to the queue; the
// next start resumes them from it (as it does a job whose worker was killed outright).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "api_client.hpp"
#include "cancel_on_signal.hpp"
#include "commands.hpp"
#include "engine/error.hpp"
#include "progress.hpp"
#include "results/store.hpp"
#include "scheduler_options.hpp"
#include "sweeper/sweeps/description_json.hpp"
#include "sweeper/sweeps/result_tables.hpp"
#include "sweeper/scheduling/scheduler.hpp"
#include "sweeper/design_curves/fast_path.hpp"
#include "sweeper/sweeps/sweep.hpp"

namespace granudamp::cli {
namespace {

using nlohmann::json;

// Each job is held in memory (its scene and canonical JSON, a few KB) while the sweep is
// queued: 100,000 jobs take hundreds of MB, the schema's 1,000,000 several GB.
constexpr int kDefaultCliMaxJobs = 100000;

struct SweepArguments {
  std::filesystem::path sweep;
  std::string db;
  int workers = 0;  // 0: one per core, divided by threads-per-job
  int threads_per_job = 1;
  double checkpoint_interval_s = 300;
  bool no_settle_sharing = false;
  // The most jobs the sweep may have: it is counted before any job is made, so a larger
  // one is refused before it takes memory (docs/reliability.md "Cost").
  int max_jobs = kDefaultCliMaxJobs;
  std::string server;  // "http://HOST:PORT": submit to granudamp serve instead
  std::string token;
  SchedulerOptions scheduler;
};

// The sweep's overall state on stderr: on a terminal one line updated in place,
// otherwise a line every few seconds and when the sweep ends.
class SweepProgressLine {
 public:
  explicit SweepProgressLine(std::string name)
      : name_(std::move(name)), terminal_(isatty(fileno(stderr)) == 1) {}
  ~SweepProgressLine() {
    if (line_open_) std::fputc('\n', stderr);
  }
  SweepProgressLine(const SweepProgressLine&) = delete;
  SweepProgressLine& operator=(const SweepProgressLine&) = delete;

  void report(const sweeper::SweepProgress& p) {
    const auto now = std::chrono::steady_clock::now();
    const results::SweepCounts& c = p.counts;
    const bool over = c.queued == 0 && c.running == 0;
    if (!terminal_ && !over && now - last_line_ < std::chrono::seconds(5)) return;
    last_line_ = now;
    const std::string cancelled =
        c.cancelled > 0 ? ", " + std::to_string(c.cancelled) + " cancelled" : "";
    const std::string left = over ? "nothing" : "about " + format_duration(p.eta_s);
    char line[256];
    std::snprintf(line, sizeof line,
                  "granudamp: sweep %s: %d/%d done, %d running, %d failed%s, %s elapsed, %s left",
                  name_.c_str(), c.succeeded + c.failed + c.cancelled, c.total(), c.running,
                  c.failed, cancelled.c_str(), format_duration(p.elapsed_s).c_str(), left.c_str());
    if (terminal_) {
      std::fprintf(stderr, "\r%s\033[K", line);
      line_open_ = true;
    } else {
      std::fprintf(stderr, "%s\n", line);
    }
    std::fflush(stderr);
  }

 private:
  std::string name_;
  bool terminal_;
  bool line_open_ = false;
  std::chrono::steady_clock::time_point last_line_{};
};

// The result columns the end-of-sweep table shows: the swept parameters, then the
// damping figures with the damping effect's error bar (u, docs/results.md "The error bar"),
// and last each result's warnings, beside the numbers they are about.
std::vector<std::string> summary_columns(const sweeper::Sweep& sweep) {
  std::vector<std::string> columns = {"job_id"};
  for (const sweeper::Axis& axis : sweep.axes) {
    std::string column = sweeper::dotted_path(axis.pointer);
    std::replace(column.begin(), column.end(), '.', '_');
    columns.push_back(column);
  }
  if (sweep.repeats > 1) columns.push_back("numerics_seed");
  for (const char* column : {"transmissibility_dB", "bare_transmissibility_dB", "damping_effect_dB",
                             "damping_effect_uncertainty_dB", "wall_time_s", "status", "reused",
                             "warnings"}) {
    columns.emplace_back(column);
  }
  return columns;
}

std::string shell_quoted(const std::string& word) {
  std::string quoted = "'";
  for (const char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

int run(const SweepArguments& args) {
  const std::unique_ptr<sweeper::Scheduler> scheduler = make_scheduler(args.scheduler);
  sweeper::Sweep sweep;
  std::vector<sweeper::Job> jobs;
  try {
    sweep = sweeper::load_sweep(args.sweep, args.max_jobs);
    jobs = sweeper::expand(sweep);
    sweeper::check_runnable(sweep, jobs);
  } catch (const Error& e) {
    // The file's error as the cause: its kind picks the exit code (main.cpp), its
    // pointers stay pointers.
    throw with_cause(e, "", args.sweep.string() + " is refused", "");
  }
  const std::string db = args.db;
  std::int64_t sweep_id = 0;
  {
    results::Store store(db);
    if (!store.queue().find_sweep(sweep.name, sweep.description_json)) {
      try {
        const std::int64_t map = sweeper::answer_design_curve_jobs(store, sweep, jobs);
        if (map != 0) {
          std::fprintf(stderr, "granudamp: sweep %s: every job answered from design map %lld by "
                       "the link's closed form (no DEM run)\n", sweep.name.c_str(),
                       static_cast<long long>(map));
        } else if (sweep.design_map_auto) {
          std::fprintf(stderr, "granudamp: sweep %s: no stored map of its bed answers it within "
                       "numerics.accuracy_dB (granudamp plan --db); its jobs run as DEM\n",
                       sweep.name.c_str());
        }
      } catch (const Error& e) {
        throw with_cause(e, "", args.sweep.string() + " is refused", "");
      }
    }
    std::vector<results::NewJob> records;
    records.reserve(jobs.size());
    for (sweeper::Job& job : jobs) records.push_back(std::move(job.record));
    sweep_id = store.queue().create_sweep(sweep.name, sweep.description_json, records);
    const results::SweepCounts c = store.queue().counts(sweep_id);
    int reused = 0;
    for (const results::JobRecord& job : store.queue().jobs(sweep_id)) reused += job.reused ? 1 : 0;
    std::fprintf(stderr,
                 "granudamp: sweep %s (id %lld in %s): %d jobs, %d already succeeded (%d "
                 "reused), %d failed, %d to run\n",
                 sweep.name.c_str(), static_cast<long long>(sweep_id), db.c_str(), c.total(),
                 c.succeeded, reused, c.failed, c.queued + c.running);
  }

  sweeper::RunSettings settings;
  settings.threads_per_job = args.threads_per_job;
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  settings.workers = args.workers > 0 ? args.workers : std::max(1, cores / args.threads_per_job);
  if (args.scheduler.slurm_chosen() && args.workers == 0)
    settings.workers = kDefaultSlurmTasksAtOnce;
  settings.share_settled_beds = !args.no_settle_sharing;
  settings.checkpoint_interval_s = args.checkpoint_interval_s;
  const CancelOnSignal cancel;
  settings.stop = cancel.flag();

  sweeper::RunEnd end;
  {
    SweepProgressLine line(sweep.name);
    end = scheduler->run(db, sweep_id, settings,
                         [&line](const sweeper::SweepProgress& p) { line.report(p); });
  }
  if (const auto* slurm = dynamic_cast<const sweeper::SlurmScheduler*>(scheduler.get())) {
    const sweeper::SlurmRunStats s = slurm->stats();
    std::fprintf(stderr,
                 "granudamp: slurm: %d tasks in %d arrays submitted in %.3f s, %d results "
                 "stored in %.3f s\n",
                 s.tasks_submitted, s.arrays_submitted, s.submit_s, s.results_ingested, s.ingest_s);
  }
  if (end == sweeper::RunEnd::stopped && args.scheduler.slurm_chosen()) {
    std::fprintf(stderr,
                 "granudamp: sweep %s stopped; its Slurm tasks go on. Run the same command to "
                 "collect them, or cancel the sweep to scancel them.\n",
                 sweep.name.c_str());
    const int signal = CancelOnSignal::signal_received();
    return signal != 0 ? 128 + signal : kExitFailed;
  }
  if (end == sweeper::RunEnd::stopped) {
    const int signal = CancelOnSignal::signal_received();
    std::fprintf(stderr,
                 "granudamp: sweep %s stopped; its unfinished jobs are queued again. Run the "
                 "same command to resume.\n",
                 sweep.name.c_str());
    return signal != 0 ? 128 + signal : kExitFailed;
  }

  results::Store store(db);
  const sweeper::Table table =
      sweeper::select_columns(store.results().results_table(sweep_id), summary_columns(sweep));
  std::cout << sweeper::to_text(table);
  int failed = 0;
  for (const results::JobRecord& job : store.queue().jobs(sweep_id)) {
    if (job.status != results::JobStatus::failed) continue;
    ++failed;
    std::cout << "job " << job.job_id << " failed: " << job.error << "\n";
  }
  const std::string where = std::filesystem::absolute(db).lexically_normal().string();
  std::string example = "select ";
  for (std::size_t c = 1; c < table.columns.size() && c <= sweep.axes.size(); ++c) {
    example += table.columns[c] + ", ";
  }
  example += "damping_effect_dB from results_view where sweep_id = " + std::to_string(sweep_id);
  std::cout << "\nThe results are in " << where << " (sweep " << sweep_id << ").\n"
            << "Query them with:  sqlite3 " << shell_quoted(where) << " " << shell_quoted(example)
            << "\n"
            << "or:               granudamp results --db " << shell_quoted(where) << " --sweep "
            << sweep_id << " --format csv\n";
  if (!std::cout.flush()) return kExitFailed;
  if (end == sweeper::RunEnd::cancelled) {
    std::fprintf(stderr, "granudamp: sweep %s was cancelled\n", sweep.name.c_str());
    return kExitFailed;
  }
  return failed > 0 ? kExitFailed : kExitOk;
}

// A problem answer (RFC 9457) as one message: its detail, then each field error.
std::string problem_text(const ApiClient::Answer& a) {
  try {
    const json p = json::parse(a.body);
    std::string text = "HTTP " + std::to_string(a.status) + ": " + p.value("detail", a.body);
    return text;
  } catch (const json::exception&) {
    return "HTTP " + std::to_string(a.status) + ": " + a.body;
  }
}

int run_on_server(const SweepArguments& args) {
  sweeper::Sweep sweep;
  try {
    sweep = sweeper::load_sweep(args.sweep);
  } catch (const Error& e) {
    // The file's error as the cause: its kind picks the exit code (main.cpp), its
    // pointers stay pointers.
    throw with_cause(e, "", args.sweep.string() + " is refused", "");
  }
  ApiClient api(args.server, args.token);
  // As the server takes it: the scene file put inline (it reads no file a client names).
  const ApiClient::Answer created = api.post("/v1/sweeps", sweep.inline_json);
  if (created.status != 200 && created.status != 201) {
    const std::string message = args.sweep.string() + ": " + problem_text(created);
    if (created.status >= 400 && created.status < 500 && created.status != 401) {
      throw BadInput(message);
    }
    throw std::runtime_error(message);
  }
  const std::int64_t id = json::parse(created.body)["id"];
  const std::string path = "/v1/sweeps/" + std::to_string(id);
  std::fprintf(stderr, "granudamp: sweep %s is sweep %lld on %s (%s)\n", sweep.name.c_str(),
               static_cast<long long>(id), args.server.c_str(),
               created.status == 201 ? "queued" : "queued before: following it");

  // Follow it until it ends; Ctrl-C stops following (the server goes on).
  const CancelOnSignal cancel;
  json state;
  {
    SweepProgressLine line(sweep.name);
    const auto started = std::chrono::steady_clock::now();
    for (;;) {
      const ApiClient::Answer a = api.get(path);
      if (a.status != 200) throw std::runtime_error(path + ": " + problem_text(a));
      state = json::parse(a.body);
      sweeper::SweepProgress p;
      const json& c = state["counts"];
      p.counts = {c["queued"], c["running"], c["succeeded"], c["failed"], c["cancelled"]};
      p.elapsed_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      p.eta_s = state["eta_s"].is_number() ? state["eta_s"].get<double>() : -1.0;
      line.report(p);
      if (p.counts.queued + p.counts.running == 0 || state["status"] == "cancelled") break;
      if (cancel.flag()->load()) {
        std::fprintf(stderr,
                     "\ngranudamp: stopped following; sweep %lld goes on on the server (GET "
                     "%s%s)\n",
                     static_cast<long long>(id), args.server.c_str(), path.c_str());
        return 128 + CancelOnSignal::signal_received();
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  }

  const ApiClient::Answer results = api.get("/v1/results?sweep=" + std::to_string(id));
  if (results.status != 200) throw std::runtime_error(problem_text(results));
  const json doc = json::parse(results.body);
  sweeper::Table table;
  table.columns = doc["columns"].get<std::vector<std::string>>();
  for (const json& row : doc["rows"]) {
    std::vector<sweeper::Cell> cells;
    for (const std::string& column : table.columns) cells.push_back(sweeper::cell_of(row[column]));
    table.rows.push_back(std::move(cells));
  }
  std::cout << sweeper::to_text(sweeper::select_columns(table, summary_columns(sweep)));
  std::cout << "\nThe results are on " << args.server << ":  curl "
            << shell_quoted(args.server + "/v1/results?sweep=" + std::to_string(id) + "&format=csv")
            << "\n";
  if (!std::cout.flush()) return kExitFailed;
  const int failed = state["counts"]["failed"];
  if (state["status"] == "cancelled") {
    std::fprintf(stderr, "granudamp: sweep %s was cancelled\n", sweep.name.c_str());
    return kExitFailed;
  }
  return failed > 0 ? kExitFailed : kExitOk;
}

}  // namespace

std::string default_database() {
  if (const char* env = std::getenv("GRANUDAMP_DB"); env != nullptr && *env != '\0') return env;
  return "granudamp.sqlite";
}

void add_sweep_command(CLI::App& app, Action& action) {
  auto args = std::make_shared<SweepArguments>();
  CLI::App* sweep_app = app.add_subcommand(
      "sweep", "Queue (or resume) a parameter sweep and run its jobs; print the results table");
  sweep_app->add_option("sweep", args->sweep, "Sweep file (schemas/sweep.schema.json)")->required();
  sweep_app->add_option("--db", args->db,
                        "Results database (default: $GRANUDAMP_DB, else granudamp.sqlite)");
  sweep_app
      ->add_option("--workers", args->workers,
                   "Jobs run at once (default: the cores divided by --threads-per-job)")
      ->check(CLI::Range(1, 1 << 12));
  sweep_app->add_option("--threads-per-job", args->threads_per_job, "Engine threads of each job")
      ->check(CLI::Range(1, 1 << 12));
  sweep_app
      ->add_option("--max-jobs", args->max_jobs,
                   "Most jobs the sweep may lay out; a larger one is refused before it is "
                   "expanded (each job takes memory until it is queued)")
      ->capture_default_str()
      ->check(CLI::Range(1, sweeper::kMaxJobsLimit));
  add_checkpoint_interval_option(*sweep_app, args->checkpoint_interval_s);
  sweep_app->add_flag("--no-settle-sharing", args->no_settle_sharing,
                      "Settle every job's bed on its own (to measure what sharing saves)");
  sweep_app->add_option("--server", args->server,
                        "Submit to a granudamp serve at this address (http://HOST:PORT), "
                        "follow it there and print its results; --db and --workers are then "
                        "the server's");
  sweep_app->add_option("--token", args->token,
                        "Bearer token for --server (default: $GRANUDAMP_TOKEN)");
  add_scheduler_options(*sweep_app, args->scheduler);
  sweep_app->callback([args, &action] {
    if (args->db.empty()) args->db = default_database();
    if (args->token.empty()) {
      if (const char* env = std::getenv("GRANUDAMP_TOKEN"); env != nullptr) args->token = env;
    }
    if (!args->server.empty()) {
      action = [args] { return run_on_server(*args); };
      return;
    }
    action = [args] { return run(*args); };
  });
}

}  // namespace granudamp::cli
