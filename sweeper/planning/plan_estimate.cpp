#include "sweeper/planning/plan_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "engine/io/scene_json.hpp"
#include "engine/simulate.hpp"
#include "sweeper/design_curves/fast_path.hpp"
#include "sweeper/optimise/optimisation.hpp"
#include "sweeper/sweeps/sweep.hpp"

namespace granudamp::sweeper {
namespace {

using json = nlohmann::json;

JobEstimate estimate_job(int index, const Scene& scene, bool allow_bed_changes) {
  JobEstimate e;
  e.index = index;
  const auto* damper = std::get_if<DamperScene>(&scene);
  if (damper == nullptr) {
    e.plan.setting = "particle scene (not estimated)";
    e.plan.planned = false;
    return e;
  }
  // The loader has already applied a target's plan; choosing again gives the same plan
  // (apply_accuracy_plan sets nothing the choice reads).
  if (damper->numerics.accuracy_dB) {
    e.plan = *choose_plan(*damper, *damper->numerics.accuracy_dB);
    if (allow_bed_changes) {
      const auto any = choose_plan(*damper, *damper->numerics.accuracy_dB, true);
      if (any && any->changes_bed) e.bed_shortcut = any;
    }
  } else {
    e.plan = cost_as_given(*damper);
  }
  e.closed_form = e.plan.granules == 0;
  return e;
}

void add(Estimate& estimate, JobEstimate job) {
  if (job.plan.planned) {
    estimate.largest_promised_error_dB =
        std::max(estimate.largest_promised_error_dB.value_or(0.0), job.plan.promised_error_dB);
  } else if (!job.closed_form) {
    ++estimate.unplanned_jobs;
  }
  estimate.total_cpu_s += job.plan.predicted_cpu_s;
  ++estimate.job_count;
  estimate.jobs.push_back(std::move(job));
}

Estimate sweep_estimate(const Sweep& sweep, bool allow_bed_changes) {
  Estimate estimate;
  estimate.kind = "sweep";
  estimate.name = sweep.name;
  const std::vector<Job> jobs = expand(sweep);
  if (sweep.design_map != 0) {
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      JobEstimate job;
      job.index = static_cast<int>(i);
      job.design_curve = true;
      estimate.jobs.push_back(std::move(job));
    }
    estimate.job_count = static_cast<int>(jobs.size());
    estimate.note = "every job is answered from design map " + std::to_string(sweep.design_map) +
                    " by the link's closed form (milliseconds, no DEM run); its error bar is the "
                    "map's, measured against the coupled runs of its bed in the store";
    return estimate;
  }
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    add(estimate, estimate_job(static_cast<int>(i), jobs[i].scene, allow_bed_changes));
  }
  estimate.note =
      "jobs already in a store are reused and cost nothing; jobs that share a settled bed "
      "settle once, so the total is an upper bound";
  return estimate;
}

std::string text_of(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in)
    throw Error(ErrorKind::refused, "", file.string() + ": cannot read",
                "a scene, sweep or optimisation file");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string seconds_text(double s) {
  std::ostringstream out;
  if (s < 120) {
    out << std::fixed << std::setprecision(s < 10 ? 1 : 0) << s << " s";
  } else if (s < 7200) {
    out << std::fixed << std::setprecision(1) << s / 60 << " min";
  } else {
    out << std::fixed << std::setprecision(1) << s / 3600 << " h";
  }
  return out.str();
}

std::string short_text(double v) {
  std::ostringstream out;
  out << std::setprecision(4) << v;
  return out.str();
}

json plan_json(const AccuracyPlan& p) {
  json out = {{"setting", p.setting},
              {"planned", p.planned},
              {"time_step_s", p.time_step_s},
              {"duration_s", p.duration_s},
              {"youngs_modulus_Pa", p.youngs_modulus_Pa},
              {"changes_bed", p.changes_bed},
              {"granules", p.granules},
              {"granules_upper_bound", p.granules_upper_bound},
              {"steps", p.steps},
              {"predicted_cpu_s", p.predicted_cpu_s}};
  if (p.planned) {
    out["target_dB"] = p.target_dB;
    out["promised_error_dB"] = p.promised_error_dB;
  }
  return out;
}

}  // namespace

Estimate estimate_sweep(const Sweep& sweep, bool allow_bed_changes) {
  return sweep_estimate(sweep, allow_bed_changes);
}

Estimate estimate_optimisation(const Optimisation& o, bool allow_bed_changes, int workers) {
  Estimate estimate;
  estimate.kind = "optimisation";
  estimate.name = o.name;
  // The base scene as it runs: at the top fidelity.
  add(estimate,
      estimate_job(0,
                   o.base_scene.load(o.fidelities.empty() ? std::vector<io::Override>{}
                                                          : o.fidelities.back().set),
                   allow_bed_changes));
  estimate.rungs = plan_rungs(o);
  estimate.workers = std::max(1, workers);
  estimate.job_count = 0;
  estimate.total_cpu_s = 0;
  for (const RungPlan& r : estimate.rungs) {
    estimate.job_count += r.jobs;
    estimate.total_cpu_s += r.cpu_s;
  }
  estimate.note = "at most " + std::to_string(o.max_evaluations) +
                  " evaluations; each job costed as the base scene at its fidelity (design "
                  "values change it); designs within the noise of a rung's best are "
                  "promoted beyond the planned share";
  if (o.max_cpu_hours > 0) {
    estimate.note += "; the run stops at its budget of " + short_text(o.max_cpu_hours) +
                     " CPU-hours";
  }
  return estimate;
}

Estimate estimate_file(const std::filesystem::path& file, bool allow_bed_changes, int workers) {
  const std::string text = text_of(file);
  const json doc = json::parse(text, nullptr, false);
  if (doc.is_object() && doc.contains("kind")) {
    Estimate estimate;
    estimate.kind = "scene";
    estimate.name = file.filename().string();
    add(estimate, estimate_job(0, io::load_scene(file), allow_bed_changes));
    return estimate;
  }
  if (doc.is_object() && doc.contains("objective")) {
    return estimate_optimisation(load_optimisation(file), allow_bed_changes, workers);
  }
  return sweep_estimate(load_sweep(file), allow_bed_changes);
}

void add_design_map_offers(Estimate& estimate, results::Store& store, const Sweep& sweep) {
  if (sweep.design_map != 0) return;
  estimate.design_map_offers = design_map_offers(store, sweep);
}

json estimate_json(const Estimate& e) {
  json jobs = json::array();
  for (const JobEstimate& j : e.jobs) {
    json job = j.design_curve ? json{{"predicted_cpu_s", 0}, {"source", "design-curve"}}
                              : plan_json(j.plan);
    job["index"] = j.index;
    job["closed_form"] = j.closed_form;
    if (j.bed_shortcut) job["bed_shortcut"] = plan_json(*j.bed_shortcut);
    jobs.push_back(std::move(job));
  }
  json out = {{"kind", e.kind},
              {"name", e.name},
              {"job_count", e.job_count},
              {"predicted_cpu_s", e.total_cpu_s},
              {"unplanned_jobs", e.unplanned_jobs},
              {"cost_model_particle_steps_per_s", cost_model().particle_steps_per_s},
              {"cost_model_seconds_per_step", cost_model().seconds_per_step},
              {"cost_model_origin", cost_model().origin},
              {"jobs", jobs}};
  out["largest_promised_error_dB"] =
      e.largest_promised_error_dB ? json(*e.largest_promised_error_dB) : json(nullptr);
  if (!e.note.empty()) out["note"] = e.note;
  if (!e.design_map_offers.empty()) {
    const auto optional = [](const std::optional<double>& x) { return x ? json(*x) : json(nullptr); };
    json offers = json::array();
    for (const DesignMapOffer& o : e.design_map_offers) {
      offers.push_back({{"map_id", o.map_id},
                        {"compared", o.compared},
                        {"max_abs_error_dB", optional(o.max_abs_error_dB)},
                        {"target_dB", optional(o.target_dB)},
                        {"fits", o.fits}});
    }
    out["design_map_offers"] = offers;
  }
  if (!e.rungs.empty()) {
    json rungs = json::array();
    for (const RungPlan& r : e.rungs) {
      rungs.push_back({{"name", r.name},
                       {"fidelity", r.fidelity},
                       {"evaluations", r.evaluations},
                       {"jobs", r.jobs},
                       {"predicted_cpu_s", r.cpu_s},
                       {"one_at_a_time", r.one_at_a_time},
                       {"predicted_wall_s", rung_wall_s(r, e.workers)}});
    }
    out["rungs"] = rungs;
    out["workers"] = e.workers;
    double wall_s = 0;
    for (const RungPlan& r : e.rungs) wall_s += rung_wall_s(r, e.workers);
    out["predicted_wall_s"] = wall_s;
  }
  return out;
}

void add_accuracy_plan(json& result, const Scene& scene) {
  const auto* damper = std::get_if<DamperScene>(&scene);
  if (damper == nullptr || !damper->numerics.accuracy_dB) return;
  if (const auto plan = choose_plan(*damper, *damper->numerics.accuracy_dB)) {
    result["accuracy_plan"] = plan_json(*plan);
  }
}

std::string estimate_text(const Estimate& e) {
  std::ostringstream out;
  out << e.kind << " " << e.name << ": " << e.job_count << " job(s), predicted CPU time "
      << seconds_text(e.total_cpu_s) << " in all (one core at "
      << short_text(cost_model().particle_steps_per_s) << " particle-steps/s + "
      << short_text(cost_model().seconds_per_step) << " s a step)\n";
  const std::size_t shown = std::min<std::size_t>(e.jobs.size(), 20);
  for (std::size_t i = 0; i < shown; ++i) {
    const JobEstimate& j = e.jobs[i];
    out << "  job " << j.index << ": ";
    if (j.closed_form) {
      out << "no granules: closed form, no DEM\n";
      continue;
    }
    if (j.design_curve) {
      out << "design map: closed form, no DEM\n";
      continue;
    }
    const AccuracyPlan& p = j.plan;
    out << p.setting << ", time step " << short_text(p.time_step_s) << " s, duration "
        << short_text(p.duration_s) << " s, " << (p.granules_upper_bound ? "at most " : "")
        << short_text(p.granules) << " granules, " << seconds_text(p.predicted_cpu_s) << " CPU";
    if (p.planned) {
      out << "; promised error " << short_text(p.promised_error_dB) << " dB (target "
          << short_text(p.target_dB) << " dB)";
    } else {
      out << "; no numerics.accuracy_dB, no promise";
    }
    out << "\n";
    if (j.bed_shortcut) {
      out << "    with a bed change (" << j.bed_shortcut->setting << ", Young's modulus "
          << short_text(j.bed_shortcut->youngs_modulus_Pa)
          << " Pa): " << seconds_text(j.bed_shortcut->predicted_cpu_s) << " CPU, promised error "
          << short_text(j.bed_shortcut->promised_error_dB)
          << " dB; not applied by a run: set it in the scene yourself\n";
    }
  }
  if (e.jobs.size() > shown) out << "  ... and " << e.jobs.size() - shown << " more job(s)\n";
  if (e.largest_promised_error_dB) {
    out << "largest promised error: " << short_text(*e.largest_promised_error_dB) << " dB\n";
  }
  if (e.unplanned_jobs > 0) {
    out << e.unplanned_jobs << " job(s) without numerics.accuracy_dB: costed as given\n";
  }
  if (!e.rungs.empty()) {
    out << "planned per rung (wall times on " << e.workers << " worker(s) of one core each):\n";
    double wall_s = 0;
    for (const RungPlan& r : e.rungs) {
      wall_s += rung_wall_s(r, e.workers);
      out << "  " << r.name << ": " << r.evaluations << " evaluation(s), " << r.jobs
          << " job(s), " << seconds_text(r.cpu_s) << " CPU, " << seconds_text(rung_wall_s(r, e.workers))
          << " wall" << (r.one_at_a_time ? " (one design at a time)" : "") << "\n";
    }
    out << "predicted wall time: " << seconds_text(wall_s) << " on " << e.workers
        << " worker(s)\n";
  }
  if (!e.note.empty()) out << "note: " << e.note << "\n";
  for (const DesignMapOffer& o : e.design_map_offers) {
    out << "fast path: design map " << o.map_id << " answers every job by closed form; ";
    if (o.compared == 0) {
      out << "its error is not measured (no coupled run of its bed in the store)";
    } else {
      out << "its error against " << o.compared << " coupled run(s) of its bed is at most "
          << short_text(*o.max_abs_error_dB) << " dB";
      if (o.target_dB) {
        out << (o.fits ? ", within" : ", above") << " numerics.accuracy_dB = "
            << short_text(*o.target_dB) << " dB";
      }
    }
    out << (o.fits ? "; add \"design_map\": " + std::to_string(o.map_id) + " to the sweep" : "")
        << "\n";
  }
  out << "cost model: " << cost_model().origin << "\n";
  return out.str();
}

}  // namespace granudamp::sweeper
