#include "sweeper/job_runner.hpp"

#include <chrono>
#include <nlohmann/json.hpp>

#include "engine/io/result_json.hpp"
#include "engine/io/scene_json.hpp"
#include "engine/simulate.hpp"
#include "sweeper/plan_estimate.hpp"

namespace granudamp::sweeper {
namespace {

using nlohmann::json;

// Every number and boolean of a result, by dotted name ("energy.dissipated_normal_J");
// strings, nulls and arrays (warnings) are not scalars.
void flatten(const json& value, const std::string& name,
             std::vector<std::pair<std::string, double>>& out) {
  if (value.is_object()) {
    for (const auto& [key, member] : value.items()) {
      flatten(member, name.empty() ? key : name + "." + key, out);
    }
  } else if (value.is_boolean()) {
    out.emplace_back(name, value.get<bool>() ? 1.0 : 0.0);
  } else if (value.is_number()) {
    out.emplace_back(name, value.get<double>());
  }
}

// Settling is the first part of a job that settles its own bed. Steps cost alike in both
// phases (the same granules, the same step), so settling's share of the job is its
// longest time over the whole: settle_max_s / (settle_max_s + duration_s). A bed that
// settles early jumps the progress forward rather than holding it back, so the ETA is an
// upper bound while settling and the rate of the steps themselves after it.
double settle_share(const Scene& scene) {
  const auto* damper = std::get_if<DamperScene>(&scene);
  if (damper == nullptr) return 0;
  const double settle_s = damper->numerics.settle_max_s, excite_s = damper->numerics.duration_s;
  return settle_s > 0 && excite_s > 0 ? settle_s / (settle_s + excite_s) : 0;
}

}  // namespace

RunOptions job_run_options(const JobSettings& settings) {
  RunOptions options;
  options.threads = settings.threads;
  options.cancel = settings.cancel;
  return options;
}

results::JobOutput run_job(const results::JobRecord& job, results::Store& store,
                           SettledBedCache& beds, const JobSettings& settings) {
  return run_job(
      job,
      [&](const std::string& key, const std::function<SettledBed()>& settle) {
        return beds.get(key, store, settle);
      },
      settings);
}

results::JobOutput run_job(const results::JobRecord& job, const BedSource& beds,
                           const JobSettings& settings) {
  const auto started = std::chrono::steady_clock::now();
  const Scene scene = io::parse_scene(job.scene_json, {}, "job " + std::to_string(job.job_id));
  RunOptions options = job_run_options(settings);
  const double share = settle_share(scene);
  double settled = 0;  // the progress at which settling here ended (0: none here)
  bool settling = false;
  options.on_progress = [&](const Progress& p) {
    if (!settings.on_progress) return;
    if (p.phase == "settle") {
      settling = true;
      settled = share * p.fraction;
      settings.on_progress(settled);
    } else {
      settings.on_progress(settling ? settled + (1 - settled) * p.fraction : p.fraction);
    }
  };

  json result;
  std::vector<SeriesSample> series;
  if (const auto* damper = std::get_if<DamperScene>(&scene)) {
    DamperResult r;
    if (settings.share_settled_beds && !job.settle_key.empty()) {
      const std::shared_ptr<const SettledBed> bed =
          beds(job.settle_key, [&] { return settle_damper(*damper, options); });
      r = run_damper_from(*damper, *bed, options);
      r.stats.steps += bed->steps;
    } else {
      r = run_damper(*damper, options);
    }
    result = io::result_to_json(r);
    add_accuracy_plan(result, scene);
    series = std::move(r.series);
  } else {
    result = io::result_to_json(run_particles(std::get<ParticleScene>(scene), options));
  }

  results::JobOutput output;
  output.wall_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  result["wall_time_s"] = output.wall_time_s;
  flatten(result, "", output.scalars);
  output.result_json = result.dump();
  output.series.reserve(6 * series.size());
  for (const SeriesSample& s : series) {
    output.series.insert(output.series.end(), {s.t_s, s.z1_m, s.z2_m, s.floor_force_N,
                                               s.ceiling_force_N, s.wall_force_N});
  }
  return output;
}

}  // namespace granudamp::sweeper
