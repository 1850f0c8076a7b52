// Running an optimisation: design points evaluated as sweeps in the store, driven by
// NLopt (docs/optimise.md).
#include <nlopt.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <set>
#include <thread>
#include <tuple>

#include "results/digest.hpp"
#include "sweeper/design_curves/fast_path.hpp"
#include "sweeper/optimise/optimisation.hpp"
#include "sweeper/optimise/optimisation_internal.hpp"

namespace granudamp::sweeper {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// How often the watcher looks for a halt (a signal, the optimisation cancelled).
constexpr auto kHaltWatchInterval = std::chrono::milliseconds(250);
// A result constraint counts as met within this fraction of its bound's size (or
// absolutely, for a bound of 0): COBYLA ends on the boundary up to rounding.
constexpr double kConstraintTolerance = 1e-6;

// Raised inside an evaluation when the run must stop now (stop flag, or cancelled).
struct Halted {};
// The budget or the wall-time limit is spent: a normal end.
struct BudgetSpent {};
// The polish's last steps all fell inside the noise: a normal end of the polish.
struct InsideTheNoise {};

// A design point to evaluate: where, at which fidelity, with how many runs, and why.
struct Point {
  std::vector<double> unit;  // each variable's u in [0, 1]
  std::vector<double> design = {};  // design_of(unit), or the design evaluated at a lower rung
  int fidelity = 0;
  int repeats = 1;
  std::string stage;  // "grid", "promoted", "polish", "confirm"
};

// One design point's outcome.
struct Evaluation {
  std::vector<double> design;  // in the variables' order, in their units
  std::optional<double> objective, scatter;
  std::optional<double> uncertainty;      // combined standard uncertainty of the objective
  std::vector<double> constraint_values;  // per result constraint (NaN when failed)
  bool feasible = false;
  std::int64_t sweep_id = 0;
  std::string error;
  int fidelity = 0, repeats = 1;
  std::string stage;
  double planned_cpu_s = 0;  // the cost model's CPU time of the jobs it queued
};

double sample_deviation(const std::vector<double>& values) {
  if (values.size() < 2) return 0;
  double mean = 0;
  for (const double v : values) mean += v;
  mean /= static_cast<double>(values.size());
  double sum = 0;
  for (const double v : values) sum += (v - mean) * (v - mean);
  return std::sqrt(sum / static_cast<double>(values.size() - 1));
}

double reduce(const std::vector<double>& values, Reduce how) {
  switch (how) {
    case Reduce::min:
      return *std::min_element(values.begin(), values.end());
    case Reduce::max:
      return *std::max_element(values.begin(), values.end());
    case Reduce::mean:
      break;
  }
  double sum = 0;
  for (const double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}


// How far a constraint value is on the wrong side of its bounds, relative to the bound's
// size (<= 0: met).
double violation(const ResultConstraint& c, double value) {
  double worst = -std::numeric_limits<double>::infinity();
  if (c.max) worst = std::max(worst, (value - *c.max) / std::max(std::abs(*c.max), 1e-300));
  if (c.min) worst = std::max(worst, (*c.min - value) / std::max(std::abs(*c.min), 1e-300));
  return worst;
}

class OptimisationRun {
 public:
  OptimisationRun(const std::string& db_path, std::int64_t id, Optimisation opt,
                  const SweepRunner& run_sweep, const std::atomic<bool>& halt,
                  const OptimisationProgressCallback& progress)
      : store_(db_path),
        id_(id),
        opt_(std::move(opt)),
        run_sweep_(run_sweep),
        halt_(halt),
        progress_(progress),
        started_(Clock::now()),
        opt_hash_(results::sha256_hex(opt_.description_json)) {
    for (results::IterationRecord& it : store_.optimisations().iterations(id_)) {
      stored_[it.evaluation] = std::move(it);
    }
    const std::int64_t map = opt_.design_map_auto ? auto_design_map(store_, opt_) : opt_.design_map;
    if (map != 0) design_map_ = design_curve_source(store_, map);
  }

  // The whole run; throws Halted when stopped or cancelled.
  void run() {
    search_budget_ = opt_.max_evaluations - opt_.confirm_designs;
    if (opt_.max_cpu_hours > 0 && opt_.confirm_designs > 0) {
      reserved_cpu_s_ = plan_rungs(opt_).back().cpu_s;  // the confirmation's
    }
    try {
      search();
    } catch (const BudgetSpent&) {
      // the search's budget ran out inside a batch: confirm what it found
    }
    confirm();
  }

  int evaluations() const { return evaluations_; }
  void report_end() { report(true); }
  bool has_best() const { return best_.has_value(); }
  const std::string& last_error() const { return last_error_; }
  std::int64_t running_sweep() const { return running_sweep_; }
  // " at the top fidelity (NAME)" where there is a ladder: only that rung's answer counts.
  std::string at_the_top() const {
    return opt_.fidelities.empty() ? std::string()
                                   : " at the top fidelity (" + opt_.fidelities.back().name + ")";
  }

 private:
  struct Best {
    double minimised;
    std::vector<double> unit;
    double uncertainty = 0;
  };

  int top() const { return std::max<int>(1, static_cast<int>(opt_.fidelities.size())) - 1; }

  // The map every evaluation is answered from (Optimisation::design_map), read once.
  std::optional<DesignCurveSource> design_map_;

  // A named algorithm from its start at the top fidelity; the default's grid at the lowest
  // fidelity, promoted rung by rung, then polished at the top (docs/optimise.md).
  void search() {
    if (opt_.algorithm != "default") {
      evaluate_base_and({});
      std::vector<double> u0(opt_.variables.size());
      for (std::size_t i = 0; i < u0.size(); ++i) {
        const DesignVariable& v = opt_.variables[i];
        u0[i] = to_unit(v, v.start.value_or(middle(v)));
      }
      run_nlopt(opt_.algorithm, u0, {});
      return;
    }
    const Grid grid = default_grid(opt_);
    grid_per_axis_ = grid.per_axis;
    std::vector<Point> rung;
    for (const std::vector<double>& u : grid.points) {
      rung.push_back({u, design_of(u), 0, opt_.repeats, "grid"});
    }
    std::vector<const Evaluation*> done = evaluate_base_and(rung);
    for (int f = 1; f <= top(); ++f) done = evaluate_points(promoted(done, f), f);
    // The polish from the best of the top rung, with steps of half the grid spacing.
    std::vector<double> u0(opt_.variables.size(), 0.5);
    if (best_) u0 = best_->unit;
    const double spacing = 1.0 / static_cast<double>(grid_per_axis_);
    run_nlopt(opt_.constraints.empty() ? "LN_SBPLX" : "LN_COBYLA", u0,
              std::vector<double>(u0.size(), 0.5 * spacing));
  }

  // Successive halving's promotion: the best `keep` share of the rung's feasible designs
  // (at least one), and every other design the rung cannot tell from its best (within
  // the coverage factor of their combined uncertainty), so that noise at a low fidelity
  // does not drop the best design. Best first.
  std::vector<Point> promoted(const std::vector<const Evaluation*>& rung, int fidelity) const {
    std::vector<const Evaluation*> feasible;
    for (const Evaluation* e : rung) {
      if (e->feasible && e->objective) feasible.push_back(e);
    }
    std::stable_sort(feasible.begin(), feasible.end(), [&](const Evaluation* a, const Evaluation* b) {
      return minimised(*a->objective) < minimised(*b->objective);
    });
    std::vector<Point> out;
    if (feasible.empty()) return out;
    const double keep = opt_.fidelities[static_cast<std::size_t>(fidelity - 1)].keep;
    const std::size_t kept = std::max<std::size_t>(
        1, static_cast<std::size_t>(std::ceil(keep * static_cast<double>(rung.size()) - 1e-9)));
    const Evaluation& best = *feasible.front();
    for (std::size_t i = 0; i < feasible.size(); ++i) {
      const Evaluation& e = *feasible[i];
      if (i >= kept && better_beyond_noise(minimised(*best.objective), best.uncertainty.value_or(0),
                                           minimised(*e.objective), e.uncertainty.value_or(0))) {
        continue;
      }
      out.push_back({unit_of(e.design), e.design, fidelity, opt_.repeats, "promoted"});
    }
    return out;
  }

  // The best `confirm_designs` designs at the top fidelity, run again with
  // `confirm_repeats` runs each; their best is the answer.
  void confirm() {
    if (opt_.confirm_designs == 0 || !best_) return;
    if (halt_.load()) throw Halted{};
    if (wall_time_spent()) return;
    confirming_ = true;
    reserved_cpu_s_ = 0;
    std::vector<std::pair<double, std::vector<double>>> ranked;  // (minimised, design)
    for (const auto& [key, e] : seen_) {
      if (e.fidelity == top() && e.feasible && e.objective && e.stage != "confirm") {
        ranked.emplace_back(minimised(*e.objective), e.design);
      }
    }
    std::sort(ranked.begin(), ranked.end());
    std::vector<Point> points;
    for (const auto& [value, design] : ranked) {
      if (points.size() == static_cast<std::size_t>(opt_.confirm_designs)) break;
      points.push_back({unit_of(design), design, top(), opt_.confirm_repeats, "confirm"});
    }
    try {
      evaluate_points(points, top());
    } catch (const BudgetSpent&) {
    }
  }

  // ---- design space: each variable as u in [0, 1] (linear, or linear in its log) -----
  static double to_unit(const DesignVariable& v, double x) {
    if (v.scale == Scale::log)
      return (std::log(x) - std::log(v.lower)) / (std::log(v.upper) - std::log(v.lower));
    return (x - v.lower) / (v.upper - v.lower);
  }
  // Rounded to 12 significant digits, as sweep ranges are: the design reads as it prints
  // (0.9, not 0.8999999999999999) and names the same jobs as a sweep over those numbers.
  static double from_unit(const DesignVariable& v, double u) {
    if (u <= 0) return v.lower;
    if (u >= 1) return v.upper;
    const double x = v.scale == Scale::log
                         ? std::exp(std::log(v.lower) + u * (std::log(v.upper) - std::log(v.lower)))
                         : v.lower + u * (v.upper - v.lower);
    char text[32];
    std::snprintf(text, sizeof text, "%.12g", x);
    return std::clamp(std::strtod(text, nullptr), v.lower, v.upper);
  }
  std::vector<double> design_of(const std::vector<double>& unit) const {
    std::vector<double> x(unit.size());
    for (std::size_t i = 0; i < unit.size(); ++i) x[i] = from_unit(opt_.variables[i], unit[i]);
    return x;
  }
  std::vector<double> unit_of(const std::vector<double>& design) const {
    std::vector<double> u(design.size());
    for (std::size_t i = 0; i < design.size(); ++i) u[i] = to_unit(opt_.variables[i], design[i]);
    return u;
  }

  // ---- evaluations -----------------------------------------------------------------------
  json design_json(const std::vector<double>& design) const {
    json d = json::object();
    for (std::size_t i = 0; i < design.size(); ++i) d[opt_.variables[i].path] = design[i];
    return d;
  }
  json constraints_json(const Evaluation& e) const {
    json c = json::object();
    for (std::size_t i = 0; i < opt_.constraints.size(); ++i) {
      const double v = i < e.constraint_values.size() ? e.constraint_values[i] : NAN;
      c[opt_.constraints[i].quantity] = std::isfinite(v) ? json(v) : json(nullptr);
    }
    return c;
  }

  // The stored evaluation `number` if it evaluated exactly `design` at that fidelity with
  // that many runs.
  std::optional<Evaluation> replay(int number, const std::vector<double>& design, const Point& p) {
    const auto found = stored_.find(number);
    if (found == stored_.end()) return std::nullopt;
    const results::IterationRecord& it = found->second;
    const json stored_design = json::parse(it.design_json);
    bool same = stored_design.size() == design.size();
    for (std::size_t i = 0; same && i < design.size(); ++i) {
      const std::string& path = opt_.variables[i].path;
      same = stored_design.contains(path) && stored_design[path].get<double>() == design[i];
    }
    // (An evaluation stored before version 12 has no stage: it ran at the one fidelity
    // with the description's repeats.)
    const int stored_repeats = it.stage.empty() ? opt_.repeats : it.repeats;
    same = same && it.fidelity == p.fidelity && stored_repeats == p.repeats;
    if (!same) {
      // The path went elsewhere (another engine version's results): forget the rest.
      store_.optimisations().delete_iterations_from(id_, number);
      stored_.erase(found, stored_.end());
      return std::nullopt;
    }
    Evaluation e;
    e.design = design;
    e.objective = it.objective;
    e.scatter = it.scatter;
    e.uncertainty = it.uncertainty;
    e.feasible = it.feasible;
    e.sweep_id = it.sweep_id;
    e.error = it.error;
    e.fidelity = p.fidelity;
    e.repeats = p.repeats;
    e.stage = p.stage;
    e.planned_cpu_s = it.planned_cpu_s;
    const json c = json::parse(it.constraints_json);
    for (const ResultConstraint& rc : opt_.constraints) {
      e.constraint_values.push_back(c.contains(rc.quantity) && c[rc.quantity].is_number()
                                        ? c[rc.quantity].get<double>()
                                        : NAN);
    }
    return e;
  }

  // Evaluates the points as one sweep (so that the pool runs them side by side) and
  // returns their outcomes in order: all of them, or with a CPU-hour budget the first
  // ones whose jobs' predicted CPU time, as if none were reused, fits in what is left.
  // Every failure of a point is its own: recorded, not thrown. An empty design is the
  // base scene (at the top fidelity).
  std::vector<Evaluation> evaluate_batch(const std::vector<Point>& points,
                                         const std::string& sweep_name) {
    std::vector<Evaluation> out(points.size());
    std::vector<results::NewJob> records;
    std::vector<std::pair<std::size_t, std::size_t>> ranges(points.size());
    json described = json::array();
    double batch_cpu_s = 0;
    for (std::size_t p = 0; p < points.size(); ++p) {
      Evaluation& e = out[p];
      e.design = points[p].design;
      e.fidelity = points[p].fidelity;
      e.repeats = points[p].repeats;
      e.stage = points[p].stage;
      Sweep point;
      point.name = sweep_name;
      point.scene = opt_.base_scene;
      if (!opt_.fidelities.empty()) {
        point.set = opt_.fidelities[static_cast<std::size_t>(e.fidelity)].set;
      }
      for (std::size_t i = 0; i < e.design.size(); ++i) {
        point.set.push_back(design_override(opt_.variables[i], e.design[i]));
      }
      if (opt_.objective.band) {
        point.axes.push_back({"excitation.frequency_Hz", "/excitation/frequency_Hz",
                              band_frequencies(*opt_.objective.band)});
      }
      point.repeats = e.repeats;
      const std::size_t begin = records.size();
      try {
        std::vector<Job> jobs = expand(point);
        if (design_map_) answer_from_map(point, jobs, *design_map_);
        double cpu_s = 0;
        for (const Job& job : jobs) cpu_s += job.record.predicted_cpu_s;
        if (!cpu_budget_fits(batch_cpu_s + cpu_s)) {
          out.resize(p);
          ranges.resize(p);
          break;
        }
        batch_cpu_s += cpu_s;
        for (Job& job : jobs) records.push_back(std::move(job.record));
      } catch (const Error& refused) {
        out[p].error = std::string("the design is not a valid scene: ") + refused.what();
      }
      ranges[p] = {begin, records.size()};
      json d = design_json(out[p].design);
      if (!opt_.fidelities.empty()) d["fidelity"] = opt_.fidelities[out[p].fidelity].name;
      if (out[p].repeats != opt_.repeats) d["repeats"] = out[p].repeats;
      described.push_back(std::move(d));
    }
    if (!records.empty()) {
      const json description = {{"optimisation", opt_hash_}, {"designs", described}};
      const std::int64_t sweep_id =
          store_.queue().create_sweep(sweep_name, description.dump(), records);
      store_.queue().reopen_sweep(sweep_id);
      // What runs (not answered by reuse) is what the CPU-hour budget is charged.
      std::set<int> to_run;
      for (const results::JobRecord& j : store_.queue().jobs(sweep_id)) {
        if (j.status == results::JobStatus::queued || j.status == results::JobStatus::running) {
          to_run.insert(j.index);
        }
      }
      for (std::size_t p = 0; p < out.size(); ++p) {
        for (std::size_t i = ranges[p].first; i < ranges[p].second; ++i) {
          if (to_run.contains(static_cast<int>(i))) out[p].planned_cpu_s += records[i].predicted_cpu_s;
        }
      }
      if (!to_run.empty()) {
        running_sweep_ = sweep_id;
        const RunEnd end = run_sweep_(sweep_id, halt_);
        if (end == RunEnd::stopped || halt_.load()) throw Halted{};
        running_sweep_ = 0;
      }
      const std::vector<results::JobRecord> jobs = store_.queue().jobs(sweep_id);
      for (std::size_t p = 0; p < out.size(); ++p) {
        if (!out[p].error.empty()) continue;
        out[p].sweep_id = sweep_id;
        read_outcome(jobs, ranges[p], out[p]);
      }
    }
    return out;
  }

  // The objective and constraint values of one point from its jobs (frequency-major,
  // repeats inner: expand()'s order), and the objective's combined standard uncertainty:
  // - each job's own where the result has one (damping_effect_uncertainty_dB: drift,
  //   setting and the studies' seed scatter; engine/uncertainty.hpp), reduced over the
  //   band as the objective is (the mean of a band by the mean of its jobs', taken as fully
  //   correlated, as their setting terms are; min or max by the chosen job's);
  // - with two or more runs, the seed term from them instead of the studies' figure: the
  //   standard error of their mean, scatter / sqrt(runs).
  // A quantity without one has only the second (0 with one run).
  void read_outcome(const std::vector<results::JobRecord>& jobs,
                    std::pair<std::size_t, std::size_t> range, Evaluation& e) {
    const std::size_t repeats = static_cast<std::size_t>(e.repeats);
    const std::size_t frequencies = (range.second - range.first) / repeats;
    std::vector<std::string> quantities = {opt_.objective.quantity};
    for (const ResultConstraint& c : opt_.constraints) quantities.push_back(c.quantity);
    const std::optional<std::string> u_name = uncertainty_quantity(opt_.objective.quantity);
    // per quantity, per repeat: the band reduced to one value
    std::vector<std::vector<double>> reduced(quantities.size());
    std::vector<double> run_u, run_seed_u;  // per repeat: the objective's u without / of seed
    for (std::size_t r = 0; r < repeats; ++r) {
      std::vector<std::vector<double>> band(quantities.size());
      std::vector<double> band_u, band_seed_u;
      for (std::size_t f = 0; f < frequencies; ++f) {
        const std::size_t index = range.first + f * repeats + r;
        const results::JobRecord* job = nullptr;
        for (const results::JobRecord& j : jobs) {
          if (static_cast<std::size_t>(j.index) == index) job = &j;
        }
        if (job == nullptr || job->status != results::JobStatus::succeeded) {
          e.error =
              job == nullptr ? "a job of the evaluation is missing"
              : job->status == results::JobStatus::failed
                  ? "job " + std::to_string(job->job_id) + " failed: " + job->error
                  : "job " + std::to_string(job->job_id) + " is " + results::to_string(job->status);
          return;
        }
        for (std::size_t q = 0; q < quantities.size(); ++q) {
          const std::optional<double> value =
              store_.results().result_scalar(job->job_id, quantities[q]);
          if (!value) {
            e.error = "job " + std::to_string(job->job_id) + " has no " + quantities[q] +
                      " in its result";
            return;
          }
          band[q].push_back(*value);
        }
        const double u =
            u_name ? store_.results().result_scalar(job->job_id, *u_name).value_or(0) : 0;
        const double seed =
            u_name ? store_.results().result_scalar(job->job_id, "uncertainty.seed_scatter_dB").value_or(0)
                   : 0;
        band_seed_u.push_back(std::min(seed, u));
        band_u.push_back(std::sqrt(std::max(0.0, u * u - seed * seed)));
      }
      for (std::size_t q = 0; q < quantities.size(); ++q) {
        reduced[q].push_back(reduce(band[q], opt_.objective.reduce));
      }
      if (opt_.objective.reduce == Reduce::mean) {
        run_u.push_back(reduce(band_u, Reduce::mean));
        run_seed_u.push_back(reduce(band_seed_u, Reduce::mean));
      } else {
        const auto chosen = std::find(band[0].begin(), band[0].end(), reduced[0].back());
        const std::size_t at = static_cast<std::size_t>(chosen - band[0].begin());
        run_u.push_back(band_u[at]);
        run_seed_u.push_back(band_seed_u[at]);
      }
    }
    e.objective = reduce(reduced[0], Reduce::mean);
    e.scatter = sample_deviation(reduced[0]);
    const double u_runs = reduce(run_u, Reduce::mean);
    const double u_seed = repeats >= 2 ? *e.scatter / std::sqrt(static_cast<double>(repeats))
                                       : reduce(run_seed_u, Reduce::mean);
    e.uncertainty = std::hypot(u_runs, u_seed);
    e.feasible = true;
    for (std::size_t c = 0; c < opt_.constraints.size(); ++c) {
      const double value = reduce(reduced[c + 1], Reduce::mean);
      e.constraint_values.push_back(value);
      if (violation(opt_.constraints[c], value) > kConstraintTolerance) e.feasible = false;
    }
  }

  // Records evaluation number `number` (stores it unless it came from the store) and
  // updates the best: the best feasible design of the top fidelity, and once the
  // confirmation has begun, the best confirmed one.
  void record(const Evaluation& e, int number, bool replayed, const std::vector<double>& unit) {
    evaluations_ = number;
    if (replayed) ++replayed_;
    spent_cpu_s_ += e.planned_cpu_s;
    if (!e.error.empty()) last_error_ = e.error;
    if (e.stage == "confirm" && !best_is_confirmed_) {
      best_is_confirmed_ = true;
      best_.reset();
    }
    bool new_best = false;
    if (e.objective) {
      const double g = minimised(*e.objective);
      worst_ = std::max(worst_.value_or(g), g);
      best_any_ = std::min(best_any_.value_or(g), g);
      if (e.feasible && e.fidelity == top() && (!best_ || g < best_->minimised)) {
        best_ = Best{g, unit, e.uncertainty.value_or(0)};
        new_best = true;
      }
    }
    if (!replayed) {
      results::IterationRecord it;
      it.optimisation_id = id_;
      it.evaluation = number;
      it.design_json = design_json(e.design).dump();
      it.objective = e.objective;
      it.scatter = e.scatter;
      it.uncertainty = e.uncertainty;
      it.constraints_json = constraints_json(e).dump();
      it.feasible = e.feasible;
      if (best_) it.best_so_far = minimised(best_->minimised);  // its own inverse
      it.new_best = new_best;
      it.sweep_id = e.sweep_id;
      it.error = e.error;
      it.fidelity = e.fidelity;
      it.repeats = e.repeats;
      it.stage = e.stage;
      it.planned_cpu_s = e.planned_cpu_s;
      store_.optimisations().put_iteration(it);
    }
    report();
  }

  void report(bool done = false) {
    if (!progress_) return;
    OptimisationProgress p;
    p.evaluations = evaluations_;
    p.max_evaluations = opt_.max_evaluations;
    if (best_) p.best_objective = minimised(best_->minimised);
    p.replayed = replayed_;
    p.stage = stage_;
    p.elapsed_s = std::chrono::duration<double>(Clock::now() - started_).count();
    p.done = done;
    progress_(p);
  }

  // NLopt minimises: the objective as it, negated for maximise (and back).
  double minimised(double objective) const {
    return opt_.objective.goal == Goal::maximise ? -objective : objective;
  }

  bool wall_time_spent() const {
    return opt_.max_wall_time_s > 0 &&
           std::chrono::duration<double>(Clock::now() - started_).count() >= opt_.max_wall_time_s;
  }
  // Whether `cpu_s` more fits in the CPU-hour budget, beside what the confirmation keeps.
  bool cpu_budget_fits(double cpu_s) const {
    return opt_.max_cpu_hours <= 0 ||
           spent_cpu_s_ + reserved_cpu_s_ + cpu_s <= opt_.max_cpu_hours * 3600;
  }
  // The evaluations the current phase may still use: the search's (the confirmation's are
  // kept aside), then all.
  int evaluation_limit() const { return confirming_ ? opt_.max_evaluations : search_budget_; }

  void check_budget() const {
    if (halt_.load()) throw Halted{};
    if (evaluations_ >= evaluation_limit()) throw BudgetSpent{};
    if (wall_time_spent()) throw BudgetSpent{};
  }

  // The base scene (stored once, not counted), at the top fidelity, then `first`
  // (numbered from 1), together.
  std::vector<const Evaluation*> evaluate_base_and(std::vector<Point> first) {
    const std::optional<results::OptimisationRecord> stored =
        store_.optimisations().optimisation(id_);
    const bool need_base = !stored || stored->base_json.empty();
    if (!need_base) spent_cpu_s_ += json::parse(stored->base_json).value("planned_cpu_s", 0.0);
    return evaluate_points(first, top(), need_base);
  }

  // Evaluates `points` (each answered from this run's evaluations or the stored history
  // where it can be, the rest as one sweep, with the base scene first if `with_base`),
  // numbered on from the last evaluation, within the budget. Returns the evaluations of
  // the points that were evaluated, in order; throws BudgetSpent after recording them
  // when the budget cut the batch short.
  std::vector<const Evaluation*> evaluate_points(std::vector<Point> points, int base_fidelity,
                                                 bool with_base = false) {
    if (!points.empty()) set_stage(points.front());
    const int room = std::max(0, evaluation_limit() - evaluations_);
    const bool cut = points.size() > static_cast<std::size_t>(room);
    if (cut) points.resize(static_cast<std::size_t>(room));
    if (halt_.load()) throw Halted{};
    std::vector<std::optional<Evaluation>> known(points.size());
    std::vector<Point> to_run;
    const int first_number = evaluations_ + 1;
    int number = first_number;  // each point not seen in this run takes the next
    for (std::size_t p = 0; p < points.size(); ++p) {
      const auto found = seen_.find(key_of(points[p].design, points[p]));
      if (found != seen_.end()) continue;  // this run's: not counted again
      known[p] = replay(number++, points[p].design, points[p]);
      if (!known[p]) to_run.push_back(points[p]);
    }
    std::vector<Evaluation> fresh;
    if (with_base || !to_run.empty()) {
      if (halt_.load()) throw Halted{};
      std::vector<Point> batch = to_run;
      if (with_base) batch.insert(batch.begin(), Point{{}, {}, base_fidelity, opt_.repeats, ""});
      std::string what = points.empty() ? "" : points.front().stage;
      if (what == "promoted") what = "promoted to " + fidelity_name(opt_, points.front().fidelity);
      const std::string name =
          "optimisation " + opt_.name + ": " + (with_base ? std::string("base scene") : "") +
          (with_base && !to_run.empty() ? " and " : "") +
          (to_run.empty() ? ""
                          : "evaluations " + std::to_string(first_number) + "-" +
                                std::to_string(first_number + static_cast<int>(points.size()) - 1) +
                                (what.empty() || what == "grid" ? "" : " (" + what + ")"));
      fresh = evaluate_batch(batch, name);
      if (with_base) {
        if (fresh.empty()) throw BudgetSpent{};  // not even the base fits the CPU budget
        spent_cpu_s_ += fresh.front().planned_cpu_s;
        store_base(fresh.front());
        fresh.erase(fresh.begin());
      }
    }
    std::vector<const Evaluation*> out;
    std::size_t next_fresh = 0;
    bool short_of_cpu = false;
    for (std::size_t p = 0; p < points.size(); ++p) {
      const auto found = seen_.find(key_of(points[p].design, points[p]));
      if (found != seen_.end()) {
        out.push_back(&found->second);
        continue;
      }
      const bool was_stored = known[p].has_value();
      if (!was_stored && next_fresh >= fresh.size()) {
        short_of_cpu = true;  // the CPU budget cut the batch here
        break;
      }
      Evaluation e = was_stored ? std::move(*known[p]) : std::move(fresh[next_fresh++]);
      record(e, evaluations_ + 1, was_stored, points[p].unit);
      out.push_back(&seen_.emplace(key_of(points[p].design, points[p]), std::move(e)).first->second);
    }
    if (cut || short_of_cpu) throw BudgetSpent{};
    return out;
  }
  void set_stage(const Point& p) {
    stage_ = (p.stage == "promoted" ? "promoted to " : p.stage + " at ") +
             fidelity_name(opt_, p.fidelity);
  }
  using Key = std::tuple<std::vector<double>, int, int>;  // design, fidelity, runs
  static Key key_of(const std::vector<double>& design, const Point& p) {
    return {design, p.fidelity, p.repeats};
  }

  // The base scene's values of the variables, where it has the field (null where it gives
  // an alternative instead, e.g. a fill ratio for granules.mass_kg).
  json base_design_json() const {
    const json base = json::parse(opt_.base_scene_json);
    json d = json::object();
    for (const DesignVariable& v : opt_.variables) {
      const json::json_pointer pointer(v.pointer);
      d[v.path] = base.contains(pointer) ? base.at(pointer) : json(nullptr);
    }
    return d;
  }

  void store_base(const Evaluation& e) {
    json base = {{"design", base_design_json()},
                 {"objective", e.objective ? json(*e.objective) : json(nullptr)},
                 {"scatter", e.scatter ? json(*e.scatter) : json(nullptr)},
                 {"uncertainty", e.uncertainty ? json(*e.uncertainty) : json(nullptr)},
                 {"fidelity", e.fidelity},
                 {"planned_cpu_s", e.planned_cpu_s},
                 {"constraints", constraints_json(e)},
                 {"feasible", e.feasible},
                 {"sweep_id", e.sweep_id > 0 ? json(e.sweep_id) : json(nullptr)}};
    if (!e.error.empty()) base["error"] = e.error;
    store_.optimisations().set_optimisation_base(id_, base.dump());
  }

  // One point for NLopt, at the top fidelity: from this run's evaluations (COBYLA asks the
  // constraints at the point it just evaluated; SBPLX comes back to points), from the
  // stored history, or as a new sweep. Once the best has an error bar, the polish ends
  // when 2d + 1 evaluations in a row (a probe each way along every variable, and one
  // more) have not beaten the best by more than their noise: steps inside the noise.
  const Evaluation& evaluate_point(const std::vector<double>& unit) {
    // By design, not by u: points NLopt tells apart by 1e-17 are one design once rounded.
    const Point point{unit, design_of(unit), top(), opt_.repeats, "polish"};
    if (const auto found = seen_.find(key_of(point.design, point)); found != seen_.end()) {
      return found->second;
    }
    check_budget();
    const std::optional<Best> before = best_;
    // (Throws BudgetSpent where the CPU-hour budget has no room for it.)
    const Evaluation& e = *evaluate_points({point}, top()).front();
    if (before && before->uncertainty > 0 && e.objective && e.feasible) {
      const bool gained = better_beyond_noise(minimised(*e.objective), e.uncertainty.value_or(0),
                                              before->minimised, before->uncertainty);
      steps_inside_noise_ = gained ? 0 : steps_inside_noise_ + 1;
      if (steps_inside_noise_ >= 2 * static_cast<int>(opt_.variables.size()) + 1) {
        throw InsideTheNoise{};
      }
    }
    return e;
  }

  // What NLopt is told the objective is (minimised). A failed point, and for algorithms
  // without constraints an infeasible one, gets a value worse than every value seen:
  // worst + max(1, worst - best) (+ the relative violation), so it is never the best and
  // the algorithm turns away from it.
  double nlopt_value(const Evaluation& e, bool algorithm_takes_constraints) const {
    const double barrier =
        worst_ ? *worst_ + std::max(1.0, *worst_ - best_any_.value_or(*worst_)) : 1e6;
    if (!e.objective) return barrier;
    if (e.feasible || algorithm_takes_constraints) return minimised(*e.objective);
    double total = 0;
    for (std::size_t c = 0; c < opt_.constraints.size(); ++c) {
      total += std::max(0.0, violation(opt_.constraints[c], e.constraint_values[c]));
    }
    return barrier + total;
  }

  static double objective_callback(unsigned n, const double* x, double* gradient, void* data) {
    (void)gradient;  // derivative-free algorithms only
    auto* call = static_cast<NloptCall*>(data);
    try {
      const Evaluation& e = call->run->evaluate_point(std::vector<double>(x, x + n));
      return call->run->nlopt_value(e, call->takes_constraints);
    } catch (...) {
      call->failure = std::current_exception();
      nlopt_force_stop(call->opt);
      return 0;
    }
  }

  struct ConstraintCall;
  struct NloptCall {
    OptimisationRun* run = nullptr;
    nlopt_opt opt = nullptr;
    bool takes_constraints = false;
    std::exception_ptr failure;
    std::vector<ConstraintCall> constraints;
  };
  struct ConstraintCall {
    NloptCall* call = nullptr;
    std::size_t index = 0;
  };

  // c(x) <= 0: the relative violation; a failed point violates every constraint.
  static double constraint_callback(unsigned n, const double* x, double* gradient, void* data) {
    (void)gradient;
    auto* c = static_cast<ConstraintCall*>(data);
    try {
      const Evaluation& e = c->call->run->evaluate_point(std::vector<double>(x, x + n));
      if (!e.objective) return 1;
      return violation(c->call->run->opt_.constraints[c->index], e.constraint_values[c->index]);
    } catch (...) {
      c->call->failure = std::current_exception();
      nlopt_force_stop(c->call->opt);
      return 0;
    }
  }

  void run_nlopt(const std::string& algorithm, std::vector<double> u0,
                 const std::vector<double>& initial_step) {
    if (evaluations_ >= opt_.max_evaluations) return;
    if (halt_.load()) throw Halted{};
    const unsigned n = static_cast<unsigned>(opt_.variables.size());
    nlopt_srand(opt_.seed);  // the stochastic algorithms take the same path every time
    nlopt_opt opt = nlopt_create(nlopt_algorithm_from_string(algorithm.c_str()), n);
    if (opt == nullptr) throw Error("/algorithm", "NLopt cannot create " + algorithm);
    struct Destroy {
      nlopt_opt o;
      ~Destroy() { nlopt_destroy(o); }
    } destroy{opt};
    NloptCall call;
    call.run = this;
    call.opt = opt;
    call.takes_constraints = supports_inequality_constraints(algorithm);
    const std::vector<double> zeros(n, 0.0), ones(n, 1.0);
    nlopt_set_lower_bounds(opt, zeros.data());
    nlopt_set_upper_bounds(opt, ones.data());
    nlopt_set_min_objective(opt, &objective_callback, &call);
    if (call.takes_constraints) {
      call.constraints.resize(opt_.constraints.size());
      for (std::size_t c = 0; c < opt_.constraints.size(); ++c) {
        call.constraints[c] = {&call, c};
        nlopt_add_inequality_constraint(opt, &constraint_callback, &call.constraints[c],
                                        kConstraintTolerance);
      }
    }
    // check_budget counts the evaluations; NLopt's own count includes the points answered
    // from this run's history (the grid's best, where the default's polish starts), so its
    // limit is only a guard against an algorithm that keeps asking for points it has had
    // (LN_PRAXIS near its end).
    nlopt_set_maxeval(opt, 100 * (opt_.max_evaluations - evaluations_) + 1000);
    if (opt_.xtol_rel > 0) nlopt_set_xtol_abs1(opt, opt_.xtol_rel);  // of the unit range
    if (opt_.ftol_abs > 0) nlopt_set_ftol_abs(opt, opt_.ftol_abs);
    if (opt_.ftol_rel > 0) nlopt_set_ftol_rel(opt, opt_.ftol_rel);
    if (!initial_step.empty()) nlopt_set_initial_step(opt, initial_step.data());
    for (double& u : u0) u = std::clamp(u, 0.0, 1.0);
    double minimum = 0;
    const nlopt_result result = nlopt_optimize(opt, u0.data(), &minimum);
    if (call.failure) {
      try {
        std::rethrow_exception(call.failure);
      } catch (const BudgetSpent&) {
        return;
      } catch (const InsideTheNoise&) {
        return;
      }
    }
    if (result < 0 && result != NLOPT_FORCED_STOP && result != NLOPT_ROUNDOFF_LIMITED) {
      const char* message = nlopt_get_errmsg(opt);
      last_error_ = "NLopt " + algorithm + " stopped with code " + std::to_string(result) +
                    (message ? std::string(": ") + message : std::string());
      nlopt_error_ = true;
    }
  }

 public:
  bool nlopt_error() const { return nlopt_error_; }

 private:
  results::Store store_;
  std::int64_t id_;
  Optimisation opt_;
  const SweepRunner& run_sweep_;
  const std::atomic<bool>& halt_;
  const OptimisationProgressCallback& progress_;
  Clock::time_point started_;
  std::string opt_hash_;
  std::map<int, results::IterationRecord> stored_;
  std::map<Key, Evaluation> seen_;  // this run's evaluations
  int evaluations_ = 0, replayed_ = 0;
  int search_budget_ = 0;  // evaluations for the search: the budget less the confirmations
  double spent_cpu_s_ = 0, reserved_cpu_s_ = 0;  // predicted CPU time charged, kept aside
  bool confirming_ = false, best_is_confirmed_ = false;
  int steps_inside_noise_ = 0;
  std::string stage_;  // what the run is doing, for its progress
  int grid_per_axis_ = 2;
  std::optional<Best> best_;
  std::optional<double> worst_, best_any_;  // minimised objective values seen
  std::string last_error_;
  bool nlopt_error_ = false;
  std::int64_t running_sweep_ = 0;
};

// Raises `halt` when `stop` is raised or the optimisation is cancelled in the store,
// looking every 0.25 s, until destroyed.
class Watcher {
 public:
  Watcher(const std::string& db_path, std::int64_t id, const std::atomic<bool>* stop)
      : thread_([this, db_path, id, stop] {
          std::optional<results::Store> store;
          std::unique_lock lock(mutex_);
          while (!done_) {
            if (stop != nullptr && stop->load()) halt = true;
            bool cancelled_now = false;
            try {
              if (!store) store.emplace(db_path);
              cancelled_now = store->optimisations().optimisation_cancelled(id);
            } catch (const std::exception&) {
              // a busy or unreadable store: look again next time (the run reports it)
            }
            if (cancelled_now) {
              cancelled = true;
              halt = true;
            }
            changed_.wait_for(lock, kHaltWatchInterval);
          }
        }) {}
  ~Watcher() {
    {
      const std::lock_guard lock(mutex_);
      done_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }
  Watcher(const Watcher&) = delete;
  Watcher& operator=(const Watcher&) = delete;

  std::atomic<bool> halt{false};
  std::atomic<bool> cancelled{false};

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  bool done_ = false;
  std::thread thread_;
};

}  // namespace

SweepRunner wait_for_pool(std::string db_path) {
  return [db_path = std::move(db_path)](std::int64_t sweep_id, const std::atomic<bool>& stop) {
    results::Store store(db_path);
    while (!stop.load()) {
      const results::SweepCounts counts = store.queue().counts(sweep_id);
      if (counts.queued + counts.running == 0) return RunEnd::finished;
      if (store.queue().sweep_cancelled(sweep_id)) return RunEnd::cancelled;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return RunEnd::stopped;
  };
}

OptimisationEnd run_optimisation(const std::string& db_path, std::int64_t optimisation_id,
                                 const SweepRunner& run_sweep, const std::atomic<bool>* stop,
                                 const OptimisationProgressCallback& progress) {
  results::Store store(db_path);
  const std::optional<results::OptimisationRecord> record =
      store.optimisations().optimisation(optimisation_id);
  if (!record) throw Error("", "there is no optimisation " + std::to_string(optimisation_id));
  if (record->status == results::JobStatus::succeeded) return OptimisationEnd::succeeded;
  if (record->status == results::JobStatus::failed) return OptimisationEnd::failed;
  if (record->status == results::JobStatus::cancelled || record->cancelled) {
    store.optimisations().set_optimisation_status(optimisation_id, results::JobStatus::cancelled);
    return OptimisationEnd::cancelled;
  }
  // The stored normal form is a description itself, with its scene inline.
  Optimisation opt = parse_optimisation(record->description_json, ".", "the stored optimisation");
  store.optimisations().set_optimisation_status(optimisation_id, results::JobStatus::running);

  Watcher watcher(db_path, optimisation_id, stop);
  OptimisationRun run(db_path, optimisation_id, std::move(opt), run_sweep, watcher.halt, progress);
  struct ReportEnd {
    OptimisationRun& run;
    ~ReportEnd() {
      try {
        run.report_end();
      } catch (...) {
      }
    }
  } report_end{run};
  try {
    run.run();
  } catch (const Halted&) {
    if (watcher.cancelled.load()) {
      // Make sure a pool elsewhere (a server's) stops the jobs too.
      if (run.running_sweep() > 0) store.queue().cancel_sweep(run.running_sweep());
      store.optimisations().set_optimisation_status(optimisation_id, results::JobStatus::cancelled);
      return OptimisationEnd::cancelled;
    }
    store.optimisations().set_optimisation_status(optimisation_id, results::JobStatus::queued);
    return OptimisationEnd::stopped;
  } catch (const BudgetSpent&) {
    // the budget ran out inside the first batch: a normal end
  } catch (const std::exception& e) {
    store.optimisations().set_optimisation_status(optimisation_id, results::JobStatus::failed,
                                                  e.what());
    throw;
  }
  if (watcher.cancelled.load()) {
    store.optimisations().set_optimisation_status(optimisation_id, results::JobStatus::cancelled);
    return OptimisationEnd::cancelled;
  }
  if (!run.has_best()) {
    store.optimisations().set_optimisation_status(
        optimisation_id, results::JobStatus::failed,
        "no evaluation" + run.at_the_top() + " gave a feasible design" +
            (run.last_error().empty() ? std::string() : " (last error: " + run.last_error() + ")"));
    return OptimisationEnd::failed;
  }
  store.optimisations().set_optimisation_status(
      optimisation_id, results::JobStatus::succeeded,
      run.nlopt_error() ? run.last_error() : std::string());
  return OptimisationEnd::succeeded;
}

void run_optimisation_queue(const std::string& db_path, const std::atomic<bool>& stop,
                            const OptimisationFailure& on_failure) {
  results::Store store(db_path);
  // The pool already takes every sweep's jobs: an evaluation only waits for its sweep.
  const SweepRunner pool = wait_for_pool(db_path);
  std::set<std::int64_t> ended_here;  // each is run once per process at most
  while (!stop.load()) {
    std::optional<std::int64_t> next;
    for (std::int64_t after = 0; !next;) {
      const std::vector<results::OptimisationRecord> page =
          store.optimisations().optimisations_after(after, 100);
      if (page.empty()) break;
      for (const results::OptimisationRecord& r : page) {
        // A cancelled one still queued or running (cancelled while no process ran it) is
        // run once too: run_optimisation sees the flag and records the end.
        if ((r.status == results::JobStatus::queued || r.status == results::JobStatus::running) &&
            ended_here.count(r.optimisation_id) == 0) {
          next = r.optimisation_id;
          break;
        }
      }
      after = page.back().optimisation_id;
    }
    if (!next) {
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
      continue;
    }
    try {
      if (run_optimisation(db_path, *next, pool, &stop) != OptimisationEnd::stopped) {
        ended_here.insert(*next);
      }
    } catch (const Error& e) {
      if (on_failure) on_failure(*next, e.what());
      store.optimisations().set_optimisation_status(*next, results::JobStatus::failed, e.what());
      ended_here.insert(*next);
    }
  }
}

}  // namespace granudamp::sweeper
