#include "sweeper/scheduling/job_runner.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>

#include "engine/error.hpp"
#include "engine/io/result_json.hpp"
#include "engine/io/scene_json.hpp"
#include "engine/simulate.hpp"
#include "sweeper/planning/plan_estimate.hpp"

namespace granudamp::sweeper {
namespace {

using nlohmann::json;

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

namespace {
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
}  // namespace

std::vector<std::pair<std::string, double>> result_scalars(const json& result) {
  std::vector<std::pair<std::string, double>> out;
  flatten(result, "", out);
  return out;
}

std::function<void(const CheckpointInfo&)> pause_after_checkpoint() {
  const char* file = std::getenv("GRANUDAMP_WORKER_PAUSE_FILE");
  if (file == nullptr || *file == '\0') return {};
  const char* phase = std::getenv("GRANUDAMP_WORKER_PAUSE_PHASE");
  const std::string wanted = phase != nullptr ? phase : "";
  const std::string path = file;
  return [path, wanted](const CheckpointInfo& info) {
    if (info.step <= 0 || (!wanted.empty() && info.phase != wanted)) return;
    // O_EXCL: only the first that gets here pauses (a resumed job goes on).
    const int fd = open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0644);
    if (fd < 0) return;
    const std::string said =
        std::to_string(getpid()) + " " + std::to_string(info.step) + " " + info.phase + "\n";
    const bool written = write(fd, said.data(), said.size()) == static_cast<ssize_t>(said.size());
    close(fd);
    if (!written) return;
    std::fprintf(stderr,
                 "granudamp: paused after its checkpoint at step %ld (%s), as "
                 "GRANUDAMP_WORKER_PAUSE_FILE asks\n",
                 info.step, info.phase.c_str());
    raise(SIGSTOP);
  };
}

// The engine's checkpoint options for a job: its checkpoint to resume from if it passes the
// engine's checks (else said and left out), and the wall-clock interval between two.
class JobCheckpoints {
 public:
  JobCheckpoints(const results::JobRecord& job, const JobSettings& settings) : settings_(settings) {
    options_.identity = job.identity;
    const std::string name = "job " + std::to_string(job.job_id);
    if (!settings.resume_checkpoint.empty()) {
      try {
        const CheckpointInfo info = read_checkpoint_info(settings.resume_checkpoint, job.identity);
        options_.resume = settings.resume_checkpoint;
        resumed_phase_ = info.phase;
        say(name + ": resuming from its checkpoint at step " + std::to_string(info.step) + " (" +
            info.phase + ")");
      } catch (const Error& e) {
        say(name + ": its checkpoint is dropped and the job runs from its start: " + e.what());
      }
    }
    if (!settings.save_checkpoint) return;
    options_.due = [this](bool cancelling) {
      if (cancelling) return settings_.stopping && settings_.stopping();
      return std::chrono::duration<double>(Clock::now() - last_).count() >=
             settings_.checkpoint_interval_s;
    };
    options_.write = [this, name](const std::string& blob, const CheckpointInfo& info) {
      try {
        settings_.save_checkpoint(blob, info);
      } catch (const std::exception& e) {
        // A checkpoint is insurance: the job goes on without it (the store will say what
        // is wrong again when the result is stored).
        say(name + ": a checkpoint was not kept: " + e.what());
      }
      last_ = Clock::now();
    };
  }
  const CheckpointOptions* options() const { return &options_; }
  // The phase of the checkpoint the job resumes from ("" if none).
  const std::string& resumed_phase() const { return resumed_phase_; }

 private:
  using Clock = std::chrono::steady_clock;
  void say(const std::string& line) const {
    if (settings_.log) settings_.log(line);
  }
  const JobSettings& settings_;
  CheckpointOptions options_;
  std::string resumed_phase_;
  Clock::time_point last_ = Clock::now();
};

RunOptions job_run_options(const JobSettings& settings) {
  RunOptions options;
  options.threads = settings.threads;
  options.cancel = settings.cancel;
  return options;
}

SettledBed settle_job_bed(const results::JobRecord& job, const JobSettings& settings) {
  const std::string name = "job " + std::to_string(job.job_id);
  const Scene scene = io::parse_scene(job.scene_json, {}, name);
  const auto* damper = std::get_if<DamperScene>(&scene);
  if (damper == nullptr)
    throw Error(ErrorKind::failed, "", name + ": only a damper scene settles a bed");
  RunOptions options = job_run_options(settings);
  const JobCheckpoints checkpoints(job, settings);
  options.checkpoint = checkpoints.options();
  options.on_progress = [&](const Progress& p) {
    if (settings.on_progress && p.phase == "settle") settings.on_progress(p.fraction);
  };
  return settle_damper(*damper, options);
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
  const JobCheckpoints checkpoints(job, settings);
  options.checkpoint = checkpoints.options();
  const double share = settle_share(scene);
  double settled = 0;  // the progress at which settling here ended (0: none here)
  bool settling = false;
  // A job that settles its own bed and resumes in its excitation settled before its
  // checkpoint: its progress counts that work (settling taken whole, as its share), not 0.
  // (A shared bed is another job's work: its progress starts at the excitation.)
  if (checkpoints.resumed_phase() == "excite" &&
      !(settings.share_settled_beds && !job.settle_key.empty())) {
    settling = true;
    settled = share;
  }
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
      bool settled_here = false;
      const std::shared_ptr<const SettledBed> bed = beds(job.settle_key, [&] {
        settled_here = true;
        return settle_damper(*damper, options);
      });
      r = run_damper_from(*damper, *bed, options);
      r.stats.steps += bed->steps;
      // The bed is shared: it says it resumed only to the job whose checkpoint it was.
      if (settled_here && checkpoints.resumed_phase() == "settle")
        r.stats.resumed_at_step = bed->resumed_at_step;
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
  output.scalars = result_scalars(result);
  output.result_json = result.dump();
  output.series.reserve(6 * series.size());
  for (const SeriesSample& s : series) {
    output.series.insert(output.series.end(), {s.t_s, s.z1_m, s.z2_m, s.floor_force_N,
                                               s.ceiling_force_N, s.wall_force_N});
  }
  return output;
}

}  // namespace granudamp::sweeper
