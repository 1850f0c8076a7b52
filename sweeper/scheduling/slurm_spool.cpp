#include "sweeper/scheduling/slurm_spool.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "engine/error.hpp"
#include "engine/io/json_text.hpp"
#include "engine/io/scene_json.hpp"
#include "sweeper/scheduling/job_runner.hpp"
#include "sweeper/sweeps/settled_beds.hpp"

namespace granudamp::sweeper::slurm {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const char* kind_name(TaskFile::Kind kind) {
  return kind == TaskFile::Kind::run ? "run" : "settle";
}

template <class T>
T field(const json& doc, const char* name, const fs::path& file) {
  try {
    return doc.at(name).get<T>();
  } catch (const json::exception&) {
    throw Error(
        "", file.string() + ": the task file's \"" + name + "\" is missing or of the wrong type");
  }
}

// A field a task file written before checkpoints (or by hand) may leave out: `otherwise`
// then; present, it must be of the type.
template <class T>
T field_or(const json& doc, const char* name, const fs::path& file, T otherwise) {
  return doc.contains(name) ? field<T>(doc, name, file) : otherwise;
}

// A NaN series value is written as null (JSON has no NaN) and read back as NaN.
double number_or_nan(const json& value) {
  return value.is_number() ? value.get<double>() : std::numeric_limits<double>::quiet_NaN();
}

}  // namespace

void write_file_atomically(const fs::path& file, const std::string& text) {
  const fs::path temporary =
      file.parent_path() / ("." + file.filename().string() + ".tmp" + std::to_string(getpid()));
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    out << text;
    out.flush();
    if (!out) throw Error(ErrorKind::failed, "", "cannot write " + temporary.string());
  }
  std::error_code ec;
  fs::rename(temporary, file, ec);
  if (ec) {
    fs::remove(temporary, ec);
    throw Error(ErrorKind::failed, "",
                "cannot rename " + temporary.string() + " to " + file.string());
  }
}

std::optional<std::string> read_file(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

void write_task_file(const fs::path& file, const TaskFile& task) {
  const json doc = {{"kind", kind_name(task.kind)},
                    {"job_id", task.job_id},
                    {"scene_json", task.scene_json},
                    {"identity", task.identity},
                    {"settle_key", task.settle_key},
                    {"threads", task.threads},
                    {"share_settled_beds", task.share_settled_beds},
                    {"result_file", task.result_file.string()},
                    {"progress_file", task.progress_file.string()},
                    {"bed_file", task.bed_file.string()},
                    {"checkpoint_file", task.checkpoint_file.string()},
                    {"checkpoint_interval_s", task.checkpoint_interval_s}};
  write_file_atomically(file, doc.dump());
}

TaskFile read_task_file(const fs::path& file) {
  const std::optional<std::string> text = read_file(file);
  if (!text) throw Error(ErrorKind::failed, "", "cannot read the task file " + file.string());
  json doc;
  try {
    doc = io::read_json(*text, "task file " + file.string());
  } catch (const Error& e) {
    throw with_cause(e, "", file.string() + " is not a task file", "", ErrorKind::failed);
  }
  TaskFile task;
  const std::string kind = field<std::string>(doc, "kind", file);
  if (kind != "run" && kind != "settle") {
    throw Error(ErrorKind::refused, "",
                file.string() + ": the task file's \"kind\" is \"" + kind + "\"",
                "\"run\", \"settle\"");
  }
  task.kind = kind == "run" ? TaskFile::Kind::run : TaskFile::Kind::settle;
  task.job_id = field<std::int64_t>(doc, "job_id", file);
  task.scene_json = field<std::string>(doc, "scene_json", file);
  task.identity = field_or<std::string>(doc, "identity", file, "");
  task.settle_key = field<std::string>(doc, "settle_key", file);
  task.threads = field<int>(doc, "threads", file);
  task.share_settled_beds = field<bool>(doc, "share_settled_beds", file);
  task.result_file = field<std::string>(doc, "result_file", file);
  task.progress_file = field<std::string>(doc, "progress_file", file);
  task.bed_file = field<std::string>(doc, "bed_file", file);
  task.checkpoint_file = field_or<std::string>(doc, "checkpoint_file", file, "");
  task.checkpoint_interval_s = field_or<double>(doc, "checkpoint_interval_s", file, 300.0);
  return task;
}

bool run_task(const TaskFile& task, const std::atomic<bool>* stop,
              const std::function<void(const CheckpointInfo&)>& checkpoint_written) {
  results::JobRecord job;
  job.job_id = task.job_id;
  job.scene_json = task.scene_json;
  job.identity = task.identity;
  job.settle_key = task.settle_key;
  JobSettings settings;
  settings.threads = task.threads;
  settings.share_settled_beds = task.share_settled_beds;
  settings.cancel = stop;
  long checkpoint_step = -1;  // of the last checkpoint this task wrote
  settings.log = [](const std::string& line) {
    std::fprintf(stderr, "granudamp worker: %s\n", line.c_str());
  };
  // A settle task's checkpoints are those of its job's settling (the job's identity), so
  // that the bed it resumes settles exactly as one never interrupted.
  if (!task.checkpoint_file.empty()) {
    settings.checkpoint_interval_s = task.checkpoint_interval_s;
    // Every stop of a task is one to be run again: the owner decides whether it is.
    settings.stopping = [] { return true; };
    settings.save_checkpoint = [&task, &checkpoint_step, &checkpoint_written](
                                   const std::string& blob, const CheckpointInfo& info) {
      write_file_atomically(task.checkpoint_file, blob);
      checkpoint_step = info.step;
      if (checkpoint_written) checkpoint_written(info);
    };
    if (std::optional<std::string> blob = read_file(task.checkpoint_file))
      settings.resume_checkpoint = std::move(*blob);
  }
  settings.on_progress = [&task](double fraction) {
    try {
      write_file_atomically(task.progress_file, std::to_string(fraction));
    } catch (const Error&) {
      // Progress is a courtesy; the result file is what counts.
    }
  };
  json outcome;
  try {
    if (task.kind == TaskFile::Kind::settle) {
      const SettledBed bed = settle_job_bed(job, settings);
      write_file_atomically(task.bed_file, encode_settled_bed(bed));
      outcome = {{"settled", task.settle_key}, {"resumed_at_step", bed.resumed_at_step}};
    } else {
      const BedSource beds = [&task](const std::string&,
                                     const std::function<SettledBed()>& settle) {
        if (const std::optional<std::string> blob = read_file(task.bed_file)) {
          return std::make_shared<const SettledBed>(decode_settled_bed(*blob));
        }
        return std::make_shared<const SettledBed>(settle());
      };
      const results::JobOutput output = run_job(job, beds, settings);
      json scalars = json::object();
      for (const auto& [name, value] : output.scalars) scalars[name] = value;
      json series = json::array();
      for (const double v : output.series) series.push_back(std::isfinite(v) ? json(v) : json());
      outcome = {{"result_json", output.result_json},
                 {"scalars", scalars},
                 {"series", series},
                 {"wall_time_s", output.wall_time_s}};
    }
  } catch (const Cancelled&) {
    outcome = {{"stopped", true}, {"checkpoint_step", checkpoint_step}};
  } catch (const std::exception& e) {
    outcome = {{"error", e.what()}};
  }
  outcome["job_id"] = task.job_id;
  write_file_atomically(task.result_file, outcome.dump());
  return outcome.contains("result_json") || outcome.contains("settled");
}

std::optional<TaskOutcome> read_outcome(const fs::path& result_file) {
  const std::optional<std::string> text = read_file(result_file);
  if (!text) return std::nullopt;
  const std::string damaged = result_file.string() + " is a damaged result file";
  const json doc = [&] {
    try {
      return io::read_json(*text, "result file " + result_file.string());
    } catch (const Error& e) {
      throw with_cause(e, "", damaged, "", ErrorKind::failed);
    }
  }();
  try {
    TaskOutcome outcome;
    if (doc.value("stopped", false)) {
      outcome.stopped = true;
      outcome.checkpoint_step = doc.value("checkpoint_step", -1L);
    } else if (doc.contains("error")) {
      outcome.error = doc["error"].get<std::string>();
      if (outcome.error.empty()) outcome.error = "the task failed without a message";
    } else if (doc.contains("result_json")) {
      results::JobOutput output;
      output.result_json = doc["result_json"].get<std::string>();
      for (const auto& [name, value] : doc["scalars"].items()) {
        output.scalars.emplace_back(name, value.get<double>());
      }
      for (const json& v : doc["series"]) output.series.push_back(number_or_nan(v));
      output.wall_time_s = doc["wall_time_s"].get<double>();
      outcome.output = std::move(output);
    }
    return outcome;
  } catch (const json::exception&) {
    // A field of the wrong type (the library's message names no field; the file is the
    // worker's own, so what a person needs is which file).
    throw Error(ErrorKind::failed, "", damaged + ": a field is missing or of the wrong type");
  }
}

}  // namespace granudamp::sweeper::slurm
