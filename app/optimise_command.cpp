// granudamp optimise OPT.json [--db FILE] [--workers N] [--threads-per-job N]
//                             [--format text|json]
//
// Checks the optimisation (refused before anything is queued if anything is wrong),
// queues it in the database or finds it there (the same name and description: resume),
// runs it with every evaluation's jobs on a pool of workers in this process, shows the
// evaluations used and the best so far on stderr, and prints the best design, its
// objective with the scatter over the repeats and the base scene's for comparison
// (--format json: the whole stored optimisation as one JSON object).
// SIGINT/SIGTERM: the running jobs go back to the queue; the same command resumes.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "cancel_on_signal.hpp"
#include "commands.hpp"
#include "engine/error.hpp"
#include "progress.hpp"
#include "results/store.hpp"
#include "scheduler_options.hpp"
#include "sweeper/sweeps/description_json.hpp"
#include "sweeper/optimise/optimisation.hpp"
#include "sweeper/sweeps/result_tables.hpp"
#include "sweeper/scheduling/scheduler.hpp"

namespace granudamp::cli {
namespace {

using nlohmann::json;

struct OptimiseArguments {
  std::filesystem::path optimisation;
  std::string db;
  int workers = 0;  // 0: one per core, divided by threads-per-job
  int threads_per_job = 1;
  std::string format = "text";
  SchedulerOptions scheduler;
};

std::string number(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.6g", value);
  return text;
}

std::string number_or_dash(const json& value) {
  return value.is_number() ? number(value.get<double>()) : "-";
}

// Evaluations used and the best so far on stderr: on a terminal one line updated in
// place, otherwise a line every few seconds and at the end.
class OptimisationProgressLine {
 public:
  // `ladder`: the optimisation has fidelities (its best counts at the top one only).
  OptimisationProgressLine(std::string name, std::string quantity, bool ladder)
      : name_(std::move(name)),
        quantity_(std::move(quantity)),
        ladder_(ladder),
        terminal_(isatty(fileno(stderr)) == 1) {}
  ~OptimisationProgressLine() {
    if (line_open_) std::fputc('\n', stderr);
  }
  OptimisationProgressLine(const OptimisationProgressLine&) = delete;
  OptimisationProgressLine& operator=(const OptimisationProgressLine&) = delete;

  // After each evaluation.
  void report(const sweeper::OptimisationProgress& p) {
    last_ = p;
    jobs_.reset();
    print(p.done);
  }
  // While an evaluation's sweep runs (about twice a second): its jobs.
  void report_jobs(const sweeper::SweepProgress& p) {
    jobs_ = p;
    print(false);
  }

 private:
  void print(bool over) {
    const auto now = std::chrono::steady_clock::now();
    if (!terminal_ && !over && now - last_line_ < std::chrono::seconds(5)) return;
    last_line_ = now;
    const sweeper::OptimisationProgress& p = last_;
    // With a fidelity ladder only the top fidelity's designs count as the best.
    const std::string best = p.best_objective ? "best " + quantity_ + " " + number(*p.best_objective)
                             : ladder_        ? "no feasible design at the top fidelity yet"
                                              : "no feasible design yet";
    // The rung it is on, where there is more than the one (a ladder, or the confirmation).
    const std::string stage =
        ladder_ || p.stage.starts_with("confirm") ? " (" + p.stage + ")" : std::string();
    const std::string replayed =
        p.replayed > 0 ? " (" + std::to_string(p.replayed) + " from the store)" : "";
    std::string running;
    if (jobs_) {
      const results::SweepCounts& c = jobs_->counts;
      running = "; evaluating: " + std::to_string(c.succeeded + c.failed + c.cancelled) + "/" +
                std::to_string(c.total()) + " jobs done";
    }
    const double elapsed_s = std::chrono::duration<double>(now - started_).count();
    char line[512];
    std::snprintf(line, sizeof line,
                  "granudamp: optimisation %s: %d/%d evaluations%s%s, %s, %s elapsed%s",
                  name_.c_str(), p.evaluations, p.max_evaluations, replayed.c_str(), stage.c_str(),
                  best.c_str(),
                  format_duration(elapsed_s).c_str(), running.c_str());
    if (terminal_) {
      std::fprintf(stderr, "\r%s\033[K", line);
      line_open_ = true;
    } else {
      std::fprintf(stderr, "%s\n", line);
    }
    std::fflush(stderr);
  }

  std::string name_, quantity_;
  bool ladder_;
  bool terminal_;
  bool line_open_ = false;
  std::chrono::steady_clock::time_point started_ = std::chrono::steady_clock::now();
  std::chrono::steady_clock::time_point last_line_{};
  sweeper::OptimisationProgress last_;
  std::optional<sweeper::SweepProgress> jobs_;
};

// The end of a run as text: the best design, its objective and the base scene's, and the
// history as a table.
void print_text(const json& doc, std::ostream& out) {
  const std::string quantity = doc["quantity"];
  out << "optimisation " << doc["name"].get<std::string>() << " (id " << doc["id"]
      << "): " << doc["status"].get<std::string>() << ", " << doc["evaluations"] << " of "
      << doc["max_evaluations"] << " evaluations, algorithm " << doc["algorithm"].get<std::string>()
      << ", " << doc["goal"].get<std::string>() << " " << quantity << "\n\n";
  const json& history = doc["history"];
  std::vector<std::string> paths;  // in the description's order
  for (const json& variable : doc["variables"]) paths.push_back(variable["path"]);
  sweeper::Table table;
  table.columns = {"evaluation"};
  table.columns.insert(table.columns.end(), paths.begin(), paths.end());
  const bool ladder = doc["rungs"].size() > 1;
  std::vector<std::string> after = {"u", "scatter", "repeats", "stage"};
  if (ladder) after.emplace_back("fidelity");
  for (const char* column : {"feasible", "best_so_far", "sweep_id", "error"}) after.emplace_back(column);
  table.columns.insert(table.columns.end(), after.begin(), after.end());
  table.columns.insert(table.columns.begin() + 1 + static_cast<long>(paths.size()), quantity);
  const auto cell = [](const json& value) { return sweeper::cell_of(value); };
  for (const json& row : history) {
    std::vector<sweeper::Cell> cells = {cell(row["evaluation"])};
    for (const std::string& path : paths) cells.push_back(cell(row["design"][path]));
    cells.push_back(cell(row["objective"]));
    cells.push_back(cell(row["uncertainty"]));
    cells.push_back(cell(row["scatter"]));
    cells.push_back(cell(row["repeats"]));
    cells.push_back(cell(row["stage"]));
    if (ladder) cells.push_back(cell(doc["rungs"][row["fidelity"].get<std::size_t>()]["name"]));
    cells.emplace_back(row["feasible"].get<bool>() ? "yes" : "no");
    cells.push_back(cell(row["best_so_far"]));
    cells.push_back(cell(row["sweep_id"]));
    cells.push_back(row.contains("error") ? cell(row["error"]) : sweeper::Cell{});
    table.rows.push_back(std::move(cells));
  }
  out << sweeper::to_text(table);
  out << "\n";
  if (doc["best"].is_null()) {
    out << "no feasible design was found\n";
  } else {
    const json& best = doc["best"];
    out << "best design (evaluation " << best["evaluation"] << ", sweep " << best["sweep_id"]
        << "):\n";
    for (const std::string& path : paths) {
      out << "  " << path << " = " << number_or_dash(best["design"][path]) << "\n";
    }
    out << "  " << quantity << " = " << number_or_dash(best["objective"]) << " +- "
        << number_or_dash(best["scatter"]) << " (standard deviation over the repeats)\n";
    out << "  combined standard uncertainty u = " << number_or_dash(best["uncertainty"])
        << " (the error bar is +- 2u)\n";
    std::string members;
    for (const json& e : doc["optimum_set"]) members += (members.empty() ? "" : ", ") + e.dump();
    out << "optimum set (the designs within 2 combined u of the best, which the data cannot "
           "tell from it): evaluation(s) "
        << (members.empty() ? "-" : members) << "\n";
    const json& base = doc["base"];
    if (!base.is_null() && base["objective"].is_number() && best["objective"].is_number()) {
      const double change = best["objective"].get<double>() - base["objective"].get<double>();
      out << "base scene as given (constraints not applied): " << quantity << " = "
          << number(base["objective"].get<double>()) << " +- " << number_or_dash(base["scatter"])
          << "; the best design is " << (change >= 0 ? "+" : "") << number(change) << " from it\n";
    } else if (!base.is_null() && base.contains("error")) {
      out << "base scene: failed: " << base["error"].get<std::string>() << "\n";
    }
  }
  out << "predicted CPU time of what ran: " << number(doc["planned_cpu_s"].get<double>() / 3600)
      << " CPU-hours";
  if (ladder) {
    for (const json& r : doc["rungs"]) {
      out << "; " << r["name"].get<std::string>() << ": " << r["evaluations"] << " evaluation(s), "
          << number(r["planned_cpu_s"].get<double>() / 3600) << " h";
    }
  }
  out << "\n";
}

int run(const OptimiseArguments& args) {
  const std::unique_ptr<sweeper::Scheduler> scheduler = make_scheduler(args.scheduler);
  sweeper::Optimisation optimisation;
  try {
    optimisation = sweeper::load_optimisation(args.optimisation);
  } catch (const Error& e) {
    // The file's error as the cause: its kind picks the exit code (main.cpp), its
    // pointers stay pointers.
    throw with_cause(e, "", args.optimisation.string() + " is refused", "");
  }
  std::int64_t id = 0;
  {
    results::Store store(args.db);
    id = sweeper::queue_optimisation(store, optimisation);
    std::fprintf(stderr,
                 "granudamp: optimisation %s (id %lld in %s): algorithm %s, %d variables, budget "
                 "%d evaluations, %zu already stored\n",
                 optimisation.name.c_str(), static_cast<long long>(id), args.db.c_str(),
                 optimisation.algorithm.c_str(), static_cast<int>(optimisation.variables.size()),
                 optimisation.max_evaluations, store.optimisations().iterations(id).size());
  }

  sweeper::RunSettings settings;
  settings.threads_per_job = args.threads_per_job;
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  settings.workers = args.workers > 0 ? args.workers : std::max(1, cores / args.threads_per_job);
  if (args.scheduler.slurm_chosen() && args.workers == 0)
    settings.workers = kDefaultSlurmTasksAtOnce;
  const std::string db = args.db;
  const CancelOnSignal cancel;
  sweeper::OptimisationEnd end;
  {
    OptimisationProgressLine line(optimisation.name, optimisation.objective.quantity,
                                  !optimisation.fidelities.empty());
    line.report({0, optimisation.max_evaluations, std::nullopt, 0, 0, false});
    const sweeper::SweepRunner run_sweep =
        [&db, &settings, &line, &scheduler](std::int64_t sweep_id, const std::atomic<bool>& stop) {
          sweeper::RunSettings with_stop = settings;
          with_stop.stop = &stop;
          return scheduler->run(db, sweep_id, with_stop,
                                [&line](const sweeper::SweepProgress& p) { line.report_jobs(p); });
        };
    end = sweeper::run_optimisation(
        db, id, run_sweep, cancel.flag(),
        [&line](const sweeper::OptimisationProgress& p) { line.report(p); });
  }
  if (end == sweeper::OptimisationEnd::stopped) {
    const int signal = CancelOnSignal::signal_received();
    std::fprintf(stderr,
                 "granudamp: optimisation %s stopped; what it evaluated is stored. Run the same "
                 "command to resume.\n",
                 optimisation.name.c_str());
    return signal != 0 ? 128 + signal : kExitFailed;
  }
  results::Store store(db);
  const json doc = json::parse(sweeper::optimisation_json(store, id));
  if (args.format == "json") {
    std::cout << doc.dump(2) << "\n";
  } else {
    print_text(doc, std::cout);
  }
  if (!std::cout.flush()) return kExitFailed;
  if (end == sweeper::OptimisationEnd::cancelled) {
    std::fprintf(stderr, "granudamp: optimisation %s was cancelled\n", optimisation.name.c_str());
    return kExitFailed;
  }
  if (end == sweeper::OptimisationEnd::failed) {
    std::fprintf(stderr, "granudamp: optimisation %s failed: %s\n", optimisation.name.c_str(),
                 doc.value("error", std::string("?")).c_str());
    return kExitFailed;
  }
  return kExitOk;
}

}  // namespace

void add_optimise_command(CLI::App& app, Action& action) {
  auto args = std::make_shared<OptimiseArguments>();
  CLI::App* sub = app.add_subcommand(
      "optimise", "Queue (or resume) a design optimisation and run it; print the best design");
  sub->add_option("optimisation", args->optimisation,
                  "Optimisation file (schemas/optimisation.schema.json)")
      ->required();
  sub->add_option("--db", args->db,
                  "Results database (default: $GRANUDAMP_DB, else granudamp.sqlite)");
  sub->add_option("--workers", args->workers,
                  "Jobs run at once (default: the cores divided by --threads-per-job)")
      ->check(CLI::Range(1, 1 << 12));
  sub->add_option("--threads-per-job", args->threads_per_job, "Engine threads of each job")
      ->check(CLI::Range(1, 1 << 12));
  sub->add_option("--format", args->format, "Output: text (default) or json")
      ->check(CLI::IsMember({"text", "json"}));
  add_scheduler_options(*sub, args->scheduler);
  sub->callback([args, &action] {
    if (args->db.empty()) args->db = default_database();
    action = [args] { return run(*args); };
  });
}

}  // namespace granudamp::cli
