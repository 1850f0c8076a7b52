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

#include "results/digest.hpp"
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

// One design point's outcome.
struct Evaluation {
  std::vector<double> design;  // in the variables' order, in their units
  std::optional<double> objective, scatter;
  std::vector<double> constraint_values;  // per result constraint (NaN when failed)
  bool feasible = false;
  std::int64_t sweep_id = 0;
  std::string error;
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

// Band frequencies as sweeps lay out a range: equal differences, both ends exact,
// rounded to 12 significant digits.
std::vector<double> band_frequencies(const Band& band) {
  std::vector<double> f(static_cast<std::size_t>(band.num));
  for (int i = 0; i < band.num; ++i) {
    const double x = band.num == 1 ? band.start_Hz
                                   : band.start_Hz + (band.stop_Hz - band.start_Hz) * i /
                                                         static_cast<double>(band.num - 1);
    char text[32];
    std::snprintf(text, sizeof text, "%.12g", x);
    f[static_cast<std::size_t>(i)] = std::strtod(text, nullptr);
  }
  if (band.num > 1) f.back() = band.stop_Hz;
  return f;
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
  }

  // The whole run; throws Halted when stopped or cancelled.
  void run() {
    const bool batched = opt_.algorithm == "default";
    std::vector<std::vector<double>> grid;
    if (batched) grid = grid_points();
    evaluate_base_and(grid);
    if (!batched) {
      std::vector<double> u0(opt_.variables.size());
      for (std::size_t i = 0; i < u0.size(); ++i) {
        const DesignVariable& v = opt_.variables[i];
        u0[i] = to_unit(v, v.start.value_or(middle(v)));
      }
      run_nlopt(opt_.algorithm, u0, {});
      return;
    }
    // The default: polish from the best grid point, with steps of half the grid spacing.
    std::vector<double> u0(opt_.variables.size(), 0.5);
    if (best_) u0 = best_->unit;
    const double spacing = 1.0 / static_cast<double>(grid_per_axis_);
    run_nlopt(opt_.constraints.empty() ? "LN_SBPLX" : "LN_COBYLA", u0,
              std::vector<double>(u0.size(), 0.5 * spacing));
  }

  int evaluations() const { return evaluations_; }
  void report_end() { report(true); }
  bool has_best() const { return best_.has_value(); }
  const std::string& last_error() const { return last_error_; }
  std::int64_t running_sweep() const { return running_sweep_; }

 private:
  struct Best {
    double minimised;
    std::vector<double> unit;
  };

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

  // The default's first phase: a cell-centred grid of n points per variable, n^d at most
  // half the budget (n >= 2); where even 2^d is more, a rank-1 lattice of half the budget
  // (a Latin hypercube: every variable takes every level once).
  std::vector<std::vector<double>> grid_points() {
    const std::size_t d = opt_.variables.size();
    const int half = std::max(1, opt_.max_evaluations / 2);
    int n = std::max(
        2, static_cast<int>(std::floor(std::pow(half, 1.0 / static_cast<double>(d)) + 1e-9)));
    std::vector<std::vector<double>> points;
    if (std::pow(n, static_cast<double>(d)) <= half) {
      grid_per_axis_ = n;
      const std::size_t count =
          static_cast<std::size_t>(std::llround(std::pow(n, static_cast<double>(d))));
      for (std::size_t p = 0; p < count; ++p) {
        std::vector<double> u(d);
        std::size_t rest = p;
        for (std::size_t a = d; a-- > 0;) {
          u[a] = (static_cast<double>(rest % static_cast<std::size_t>(n)) + 0.5) / n;
          rest /= static_cast<std::size_t>(n);
        }
        points.push_back(std::move(u));
      }
      return points;
    }
    // Point k takes level (k g_a mod m) of variable a, with generators g_a coprime to m so
    // that each variable runs through all m levels.
    const int m = half;
    grid_per_axis_ = m;
    // (More variables than such numbers below m take them again in turn.)
    std::vector<int> coprime;
    for (int g = 1; g <= m; ++g) {
      if (std::gcd(g, m) == 1) coprime.push_back(g);
    }
    for (int k = 0; k < m; ++k) {
      std::vector<double> u(d);
      for (std::size_t a = 0; a < d; ++a) {
        const int g = coprime[a % coprime.size()];
        u[a] = (static_cast<double>((k * g) % m) + 0.5) / m;
      }
      points.push_back(std::move(u));
    }
    return points;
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

  // The stored evaluation `number` if it evaluated exactly `design`.
  std::optional<Evaluation> replay(int number, const std::vector<double>& design) {
    const auto found = stored_.find(number);
    if (found == stored_.end()) return std::nullopt;
    const results::IterationRecord& it = found->second;
    const json stored_design = json::parse(it.design_json);
    bool same = stored_design.size() == design.size();
    for (std::size_t i = 0; same && i < design.size(); ++i) {
      const std::string& path = opt_.variables[i].path;
      same = stored_design.contains(path) && stored_design[path].get<double>() == design[i];
    }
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
    e.feasible = it.feasible;
    e.sweep_id = it.sweep_id;
    e.error = it.error;
    const json c = json::parse(it.constraints_json);
    for (const ResultConstraint& rc : opt_.constraints) {
      e.constraint_values.push_back(c.contains(rc.quantity) && c[rc.quantity].is_number()
                                        ? c[rc.quantity].get<double>()
                                        : NAN);
    }
    return e;
  }

  // Evaluates the designs as one sweep (so that the pool runs them side by side) and
  // returns their outcomes in order. Every failure of a point is its own: recorded, not
  // thrown.
  std::vector<Evaluation> evaluate_batch(const std::vector<std::vector<double>>& designs,
                                         const std::string& sweep_name) {
    std::vector<Evaluation> out(designs.size());
    std::vector<results::NewJob> records;
    std::vector<std::pair<std::size_t, std::size_t>> ranges(designs.size());
    json described = json::array();
    for (std::size_t p = 0; p < designs.size(); ++p) {
      out[p].design = designs[p];
      Sweep point;
      point.name = sweep_name;
      point.scene = opt_.base_scene;
      // An empty design is the base scene as it is.
      for (std::size_t i = 0; i < designs[p].size(); ++i) {
        point.set.push_back(design_override(opt_.variables[i], designs[p][i]));
      }
      if (opt_.objective.band) {
        point.axes.push_back({"excitation.frequency_Hz", "/excitation/frequency_Hz",
                              band_frequencies(*opt_.objective.band)});
      }
      point.repeats = opt_.repeats;
      const std::size_t begin = records.size();
      try {
        for (Job& job : expand(point)) records.push_back(std::move(job.record));
      } catch (const Error& e) {
        out[p].error = std::string("the design is not a valid scene: ") + e.what();
      }
      ranges[p] = {begin, records.size()};
      described.push_back(design_json(designs[p]));
    }
    if (!records.empty()) {
      const json description = {{"optimisation", opt_hash_}, {"designs", described}};
      const std::int64_t sweep_id =
          store_.queue().create_sweep(sweep_name, description.dump(), records);
      store_.queue().reopen_sweep(sweep_id);
      const results::SweepCounts counts = store_.queue().counts(sweep_id);
      if (counts.queued + counts.running > 0) {
        running_sweep_ = sweep_id;
        const RunEnd end = run_sweep_(sweep_id, halt_);
        if (end == RunEnd::stopped || halt_.load()) throw Halted{};
        running_sweep_ = 0;
      }
      const std::vector<results::JobRecord> jobs = store_.queue().jobs(sweep_id);
      for (std::size_t p = 0; p < designs.size(); ++p) {
        if (!out[p].error.empty()) continue;
        out[p].sweep_id = sweep_id;
        read_outcome(jobs, ranges[p], out[p]);
      }
    }
    return out;
  }

  // The objective and constraint values of one point from its jobs (frequency-major,
  // repeats inner: expand()'s order).
  void read_outcome(const std::vector<results::JobRecord>& jobs,
                    std::pair<std::size_t, std::size_t> range, Evaluation& e) {
    const std::size_t repeats = static_cast<std::size_t>(opt_.repeats);
    const std::size_t frequencies = (range.second - range.first) / repeats;
    std::vector<std::string> quantities = {opt_.objective.quantity};
    for (const ResultConstraint& c : opt_.constraints) quantities.push_back(c.quantity);
    // per quantity, per repeat: the band reduced to one value
    std::vector<std::vector<double>> reduced(quantities.size());
    for (std::size_t r = 0; r < repeats; ++r) {
      std::vector<std::vector<double>> band(quantities.size());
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
      }
      for (std::size_t q = 0; q < quantities.size(); ++q) {
        reduced[q].push_back(reduce(band[q], opt_.objective.reduce));
      }
    }
    e.objective = reduce(reduced[0], Reduce::mean);
    e.scatter = sample_deviation(reduced[0]);
    e.feasible = true;
    for (std::size_t c = 0; c < opt_.constraints.size(); ++c) {
      const double value = reduce(reduced[c + 1], Reduce::mean);
      e.constraint_values.push_back(value);
      if (violation(opt_.constraints[c], value) > kConstraintTolerance) e.feasible = false;
    }
  }

  // Records evaluation number `number` (stores it unless it came from the store) and
  // updates the best.
  void record(const Evaluation& e, int number, bool replayed, const std::vector<double>& unit) {
    evaluations_ = number;
    if (replayed) ++replayed_;
    if (!e.error.empty()) last_error_ = e.error;
    bool new_best = false;
    if (e.objective) {
      const double g = minimised(*e.objective);
      worst_ = std::max(worst_.value_or(g), g);
      best_any_ = std::min(best_any_.value_or(g), g);
      if (e.feasible && (!best_ || g < best_->minimised)) {
        best_ = Best{g, unit};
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
      it.constraints_json = constraints_json(e).dump();
      it.feasible = e.feasible;
      if (best_) it.best_so_far = minimised(best_->minimised);  // its own inverse
      it.new_best = new_best;
      it.sweep_id = e.sweep_id;
      it.error = e.error;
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
    p.elapsed_s = std::chrono::duration<double>(Clock::now() - started_).count();
    p.done = done;
    progress_(p);
  }

  // NLopt minimises: the objective as it, negated for maximise (and back).
  double minimised(double objective) const {
    return opt_.objective.goal == Goal::maximise ? -objective : objective;
  }

  void check_budget() const {
    if (halt_.load()) throw Halted{};
    if (evaluations_ >= opt_.max_evaluations) throw BudgetSpent{};
    if (opt_.max_wall_time_s > 0 &&
        std::chrono::duration<double>(Clock::now() - started_).count() >= opt_.max_wall_time_s) {
      throw BudgetSpent{};
    }
  }

  // The base scene (stored once, not counted), then `first` (numbered from 1), together.
  void evaluate_base_and(std::vector<std::vector<double>> first) {
    first.resize(
        std::min<std::size_t>(first.size(), static_cast<std::size_t>(opt_.max_evaluations)));
    const std::optional<results::OptimisationRecord> stored =
        store_.optimisations().optimisation(id_);
    const bool need_base = !stored || stored->base_json.empty();
    std::vector<std::vector<double>> to_run;
    std::vector<std::optional<Evaluation>> replayed(first.size());
    for (std::size_t p = 0; p < first.size(); ++p) {
      replayed[p] = replay(static_cast<int>(p) + 1, design_of(first[p]));
      if (!replayed[p]) to_run.push_back(design_of(first[p]));
    }
    std::vector<Evaluation> fresh;
    if (need_base || !to_run.empty()) {
      if (halt_.load()) throw Halted{};
      std::vector<std::vector<double>> batch = to_run;
      if (need_base) batch.insert(batch.begin(), std::vector<double>{});
      const std::string name =
          "optimisation " + opt_.name + ": " + (need_base ? std::string("base scene") : "") +
          (need_base && !to_run.empty() ? " and " : "") +
          (to_run.empty() ? "" : "evaluations 1-" + std::to_string(first.size()));
      fresh = evaluate_batch(batch, name);
      if (need_base) {
        store_base(fresh.front());
        fresh.erase(fresh.begin());
      }
    }
    std::size_t next_fresh = 0;
    for (std::size_t p = 0; p < first.size(); ++p) {
      const bool was_stored = replayed[p].has_value();
      const Evaluation& e = was_stored ? *replayed[p] : fresh[next_fresh++];
      record(e, static_cast<int>(p) + 1, was_stored, first[p]);
      seen_.emplace(design_of(first[p]), e);
    }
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
                 {"constraints", constraints_json(e)},
                 {"feasible", e.feasible},
                 {"sweep_id", e.sweep_id > 0 ? json(e.sweep_id) : json(nullptr)}};
    if (!e.error.empty()) base["error"] = e.error;
    store_.optimisations().set_optimisation_base(id_, base.dump());
  }

  // One point for NLopt: from this run's evaluations (COBYLA asks the constraints at the
  // point it just evaluated; SBPLX comes back to points), from the stored history, or as
  // a new sweep.
  const Evaluation& evaluate_point(const std::vector<double>& unit) {
    // By design, not by u: points NLopt tells apart by 1e-17 are one design once rounded.
    const std::vector<double> design = design_of(unit);
    if (const auto found = seen_.find(design); found != seen_.end()) return found->second;
    check_budget();
    const int number = evaluations_ + 1;
    std::optional<Evaluation> e = replay(number, design);
    const bool was_stored = e.has_value();
    if (!e) {
      e = evaluate_batch({design},
                         "optimisation " + opt_.name + ": evaluation " + std::to_string(number))
              .front();
    }
    record(*e, number, was_stored, unit);
    return seen_.emplace(design, std::move(*e)).first->second;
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
  std::map<std::vector<double>, Evaluation> seen_;  // this run's evaluations by design
  int evaluations_ = 0, replayed_ = 0;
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
        "no evaluation gave a feasible design" +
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
