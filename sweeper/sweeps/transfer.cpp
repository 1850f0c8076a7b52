#include "sweeper/sweeps/transfer.hpp"

#include <unistd.h>
#include <zlib.h>

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <vector>

#include "engine/io/json_text.hpp"
#include "engine/scene.hpp"
#include "results/digest.hpp"
#include "sweeper/design_curves/maps.hpp"

namespace granudamp::sweeper {
namespace {

using json = nlohmann::json;

constexpr const char* kFormatName = "granudamp-export";

bool ends_with(const std::string& text, const std::string& suffix) {
  return text.size() >= suffix.size() &&
         text.compare(text.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// A gzip stream, or a plain one written through zlib's transparent mode ("T"), so that one
// code path writes both; reading detects either by itself. Its failures are Errors of two
// fields: the file and what was being done, then the reason (the system's or zlib's);
// kind refused when reading (the file to import is at fault), failed when writing (a file
// that cannot be written is not the input's fault, as io::write_text says).
class GzFile {
 public:
  GzFile(const std::string& file, const char* mode)
      : name_(file == "-" ? "standard output" : file),
        path_(file),
        kind_(mode[0] == 'r' ? ErrorKind::refused : ErrorKind::failed) {
    errno = 0;
    file_ = file == "-" ? gzdopen(dup(STDOUT_FILENO), mode) : gzopen(file.c_str(), mode);
    if (file_ == nullptr) {
      fail(kind_ == ErrorKind::refused ? "cannot be opened" : "cannot be opened for writing",
           errno != 0 ? std::strerror(errno) : "zlib could not allocate its stream");
    }
  }
  ~GzFile() {
    if (file_ != nullptr) gzclose(file_);
  }
  GzFile(const GzFile&) = delete;
  GzFile& operator=(const GzFile&) = delete;

  void write_line(const json& record) {
    const std::string line = record.dump() + "\n";
    if (gzwrite(file_, line.data(), static_cast<unsigned>(line.size())) !=
        static_cast<int>(line.size())) {
      fail("cannot be written", error());
    }
  }
  void close() {
    errno = 0;
    const int rc = gzclose(file_);
    file_ = nullptr;
    if (rc != Z_OK) {
      fail("cannot be closed",
           rc == Z_ERRNO && errno != 0 ? std::strerror(errno) : "zlib error " + std::to_string(rc));
    }
  }
  std::string read_all() {
    std::string text;
    char buffer[1 << 16];
    int n = 0;
    while ((n = gzread(file_, buffer, sizeof buffer)) > 0)
      text.append(buffer, static_cast<std::size_t>(n));
    if (n < 0) fail("cannot be read", error());
    return text;
  }

 private:
  [[noreturn]] void fail(const std::string& what, const std::string& reason) const {
    throw Error(kind_, {{"", name_ + " " + what, ""}, {"", reason, ""}});
  }
  // zlib's reason for the last failure (the system's where zlib says Z_ERRNO).
  std::string error() {
    int code = 0;
    const char* message = gzerror(file_, &code);
    if (code == Z_ERRNO && errno != 0) return std::strerror(errno);
    if (message == nullptr || *message == '\0') return "zlib error " + std::to_string(code);
    // zlib writes "PATH: MESSAGE" (PATH "<fd:N>" for standard output); the file is named
    // in the first field already.
    std::string text = message;
    const std::string prefix = path_ == "-" ? text.substr(0, text.find(">: ") + 1) : path_;
    if (text.compare(0, prefix.size() + 2, prefix + ": ") == 0) text.erase(0, prefix.size() + 2);
    return text;
  }
  std::string name_;
  std::string path_;  // as zlib was given it
  ErrorKind kind_;
  gzFile file_ = nullptr;
};

json pairs_json(const std::vector<std::pair<std::string, double>>& pairs) {
  json out = json::array();
  for (const auto& [name, value] : pairs) out.push_back({name, value});
  return out;
}

// The value at `pointer` of one line's record, of the type `is_type` tests for (any type
// where it is null), or an Error at that pointer saying what is accepted. Every field of a
// line is read through these, so that a refusal names the field instead of passing on a
// JSON library's message that has no place in it.
const json& value_at(const json& record, const std::string& pointer,
                     bool (json::*is_type)() const noexcept, const char* accepted) {
  const json::json_pointer at(pointer);
  if (!record.contains(at)) throw Error(ErrorKind::refused, pointer, "is missing", accepted);
  const json& value = record.at(at);
  if (is_type != nullptr && !(value.*is_type)()) {
    throw Error(ErrorKind::refused, pointer, std::string("is a JSON ") + value.type_name(),
                accepted);
  }
  return value;
}
std::string text_at(const json& record, const std::string& pointer) {
  return value_at(record, pointer, &json::is_string, "a string").get<std::string>();
}
double number_at(const json& record, const std::string& pointer) {
  return value_at(record, pointer, &json::is_number, "a number").get<double>();
}
std::int64_t integer_at(const json& record, const std::string& pointer, std::int64_t lowest,
                        std::int64_t highest) {
  // checked_integer refuses any other type, a fraction and a number out of range itself.
  return io::checked_integer(value_at(record, pointer, nullptr, "an integer"), pointer, lowest,
                             highest);
}
std::vector<double> numbers_at(const json& record, const std::string& pointer) {
  std::vector<double> numbers;
  const json& array = value_at(record, pointer, &json::is_array, "a list of numbers");
  for (std::size_t i = 0; i < array.size(); ++i) {
    numbers.push_back(number_at(record, pointer + "/" + std::to_string(i)));
  }
  return numbers;
}

// [[name, value], ...] at `pointer`.
std::vector<std::pair<std::string, double>> pairs_from(const json& record,
                                                       const std::string& pointer) {
  std::vector<std::pair<std::string, double>> pairs;
  const std::size_t n =
      value_at(record, pointer, &json::is_array, "a list of [name, number] pairs").size();
  for (std::size_t i = 0; i < n; ++i) {
    const std::string at = pointer + "/" + std::to_string(i);
    pairs.emplace_back(text_at(record, at + "/0"), number_at(record, at + "/1"));
  }
  return pairs;
}

// The engine version that computed a result (its result.json, at `pointer`, says).
std::string result_engine_version(const std::string& result_json, const std::string& pointer) {
  const json result = json::parse(result_json, nullptr, false);
  if (result.is_discarded())
    throw Error(ErrorKind::refused, pointer, "is not JSON", "a result.json");
  const auto version = result.find("engine_version");
  return version != result.end() && version->is_string() ? version->get<std::string>() : "";
}

// "granudamp-engine 0.1.0" -> {0, 1, 0}; nullopt for anything else.
std::optional<std::vector<int>> version_numbers(const std::string& version) {
  const std::string prefix = "granudamp-engine ";
  if (version.rfind(prefix, 0) != 0) return std::nullopt;
  std::vector<int> numbers;
  std::istringstream in(version.substr(prefix.size()));
  std::string part;
  while (std::getline(in, part, '.')) {
    if (part.empty() || part.find_first_not_of("0123456789") != std::string::npos)
      return std::nullopt;
    numbers.push_back(std::stoi(part));
  }
  if (numbers.empty()) return std::nullopt;
  return numbers;
}

[[noreturn]] void refuse(const std::string& file, std::size_t line, const std::string& why,
                         std::string accepted = "") {
  throw ImportRefused(file + ":" + std::to_string(line) + ": " + why, std::move(accepted));
}

void check_header(const std::string& file, const json& header) {
  // Compared as a JSON value: a format of another type is refused here, not thrown as a
  // type error.
  if (!header.is_object() || !header.contains("format") || header.at("format") != kFormatName) {
    refuse(file, 1, "not a granudamp export",
           "a file `granudamp export` wrote; its first line is "
           "{\"format\": \"granudamp-export\", ...}");
  }
  const std::int64_t format_version = integer_at(header, "/format_version", 0, INT_MAX);
  if (format_version > kExportFormatVersion) {
    refuse(file, 1,
           "written in export format version " + std::to_string(format_version) +
               ", newer than this build reads (" + std::to_string(kExportFormatVersion) +
               "); import it with that granudamp or a later one");
  }
  const std::int64_t schema_version = integer_at(header, "/schema_version", 0, INT_MAX);
  if (schema_version > results::Store::schema_version()) {
    refuse(file, 1,
           "written from a store at schema version " + std::to_string(schema_version) +
               ", newer than this build's " + std::to_string(results::Store::schema_version()) +
               "; import it with that granudamp or a later one");
  }
  const std::string engine = text_at(header, "/engine_version");
  if (engine_is_newer(engine)) {
    refuse(file, 1,
           "written by " + engine + ", newer than this build's " + kEngineVersion +
               "; import it with that engine or a later one");
  }
}

// A design map's line: its identity must be the one its document gives (the bed, the
// engine version and the grid, sweeper/design_curves/maps.hpp), else a map would be reused
// for another bed; a map characterised by a newer engine is refused as a result is.
ExportContents::Map map_line(const std::string& file, std::size_t number, const json& record) {
  ExportContents::Map map;
  map.identity = text_at(record, "/map/identity");
  map.engine_version = text_at(record, "/map/engine_version");
  map.map_json = text_at(record, "/map/map_json");
  const json document = json::parse(map.map_json, nullptr, false);
  if (document.is_discarded()) {
    throw Error(ErrorKind::refused, "/map/map_json", "is not JSON", "a map document");
  }
  if (engine_is_newer(map.engine_version)) {
    refuse(file, number,
           "the design map " + map.identity + " was characterised by " + map.engine_version +
               ", newer than this build's " + kEngineVersion);
  }
  std::string identity;
  try {
    identity = map_identity(document);
  } catch (const Error& e) {
    throw e.within("/map/map_json");
  }
  if (identity != map.identity || document.value("engine_version", "") != map.engine_version) {
    refuse(file, number,
           "the design map " + map.identity +
               ": its identity is not the hash of its bed, engine version and grid; the file was "
               "edited or damaged, nothing was imported");
  }
  return map;
}

ExportContents parse_file(const std::string& file, const std::string& text) {
  ExportContents parsed;
  std::istringstream lines(text);
  std::string line;
  std::size_t number = 0;
  while (std::getline(lines, line)) {
    ++number;
    if (line.empty()) continue;
    try {
      const json record = io::read_json(line, "the record");
      if (number == 1) {
        check_header(file, record);
        continue;
      }
      if (record.contains("sweep")) {
        ExportContents::Sweep& sweep = parsed.sweeps[integer_at(record, "/sweep/id", 1, INT64_MAX)];
        sweep.name = text_at(record, "/sweep/name");
        sweep.description_json = text_at(record, "/sweep/description_json");
      } else if (record.contains("job")) {
        ExportContents::Job job;
        const std::int64_t sweep_id = integer_at(record, "/job/sweep", 1, INT64_MAX);
        job.index = static_cast<int>(integer_at(record, "/job/index", 0, INT_MAX));
        job.record.repeat = static_cast<int>(integer_at(record, "/job/repeat", 0, INT_MAX));
        job.record.identity = text_at(record, "/job/identity");
        job.record.scene_json = text_at(record, "/job/scene_json");
        job.record.settle_key = text_at(record, "/job/settle_key");
        job.record.parameters = pairs_from(record, "/job/parameters");
        if (!json::accept(job.record.scene_json)) refuse(file, number, "/job/scene_json: not JSON");
        const auto sweep = parsed.sweeps.find(sweep_id);
        if (sweep == parsed.sweeps.end())
          refuse(file, number, "/job/sweep: a job before its sweep");
        if (job.index != static_cast<int>(sweep->second.jobs.size())) {
          refuse(file, number,
                 "/job/index: " + std::to_string(job.index) + " out of order (expected " +
                     std::to_string(sweep->second.jobs.size()) + ")");
        }
        sweep->second.jobs.push_back(std::move(job));
        ++parsed.jobs;
      } else if (record.contains("result")) {
        results::JobOutput output;
        output.result_json = text_at(record, "/result/result_json");
        output.scalars = pairs_from(record, "/result/scalars");
        output.series = numbers_at(record, "/result/series");
        output.wall_time_s = number_at(record, "/result/wall_time_s");
        const std::string identity = text_at(record, "/result/identity");
        const std::string engine = result_engine_version(output.result_json, "/result/result_json");
        if (engine_is_newer(engine)) {
          refuse(file, number,
                 "the result of job " + identity + " was computed by " + engine +
                     ", newer than this build's " + kEngineVersion);
        }
        if (output.series.size() % 6 != 0) {
          refuse(file, number,
                 "/result/series: " + std::to_string(output.series.size()) +
                     " numbers, not whole samples of 6 (t, z1, z2, floor, ceiling, wall)");
        }
        parsed.results[identity] = std::move(output);
      } else if (record.contains("map")) {
        parsed.maps.push_back(map_line(file, number, record));
      } else {
        refuse(file, number, "a line that is none of sweep, job, result, map");
      }
    } catch (const ImportRefused&) {
      throw;
    } catch (const Error& e) {
      // What of the line is wrong, each pointer into the line's record, travels as the cause.
      throw ImportRefused(
          with_cause(e, "", file + ":" + std::to_string(number) + ": malformed", ""));
    }
  }
  if (number == 0) refuse(file, 1, "empty", "a file `granudamp export` wrote");
  // Identity is the job's scene and the engine version that ran it (docs/sweeps.md): a
  // result filed under another scene's identity would be reused for the wrong job.
  for (const auto& [id, sweep] : parsed.sweeps) {
    for (const ExportContents::Job& job : sweep.jobs) {
      const auto result = parsed.results.find(job.record.identity);
      if (result == parsed.results.end()) continue;
      const std::string engine =
          result_engine_version(result->second.result_json, "/result/result_json");
      if (results::sha256_hex(job.record.scene_json + "\n" + engine) != job.record.identity) {
        throw ImportRefused(file + ": job " + std::to_string(job.index) + " of sweep \"" +
                            sweep.name +
                            "\": its identity is not the hash of its scene and engine version (" +
                            engine + "); the file was edited or damaged, nothing was imported");
      }
    }
  }
  return parsed;
}

}  // namespace

bool engine_is_newer(const std::string& version) {
  const auto theirs = version_numbers(version);
  const auto ours = version_numbers(kEngineVersion);
  if (!theirs || !ours) {
    throw ImportRefused("engine version \"" + version + "\" is not one this build can compare",
                        "\"granudamp-engine X.Y.Z\"");
  }
  return *theirs > *ours;
}

ExportSummary export_sweeps(results::Store& store, std::int64_t sweep_id, const std::string& file) {
  std::vector<results::SweepRecord> sweeps;
  if (sweep_id != 0) {
    const auto sweep = store.queue().sweep(sweep_id);
    if (!sweep) {
      throw Error(ErrorKind::refused, "",
                  "--sweep " + std::to_string(sweep_id) + ": no such sweep in the store",
                  "the id of a sweep in the store");
    }
    sweeps.push_back(*sweep);
  } else {
    for (std::int64_t after = 0;;) {
      const auto page = store.queue().sweeps_after(after, 500);
      if (page.empty()) break;
      sweeps.insert(sweeps.end(), page.begin(), page.end());
      after = page.back().sweep_id;
    }
  }
  GzFile out(file, ends_with(file, ".gz") ? "wb6" : "wbT");
  out.write_line({{"format", kFormatName},
                  {"format_version", kExportFormatVersion},
                  {"engine_version", kEngineVersion},
                  {"schema_version", results::Store::schema_version()}});
  ExportSummary summary;
  std::map<std::string, bool> written;  // identities whose result is in the file
  for (const results::SweepRecord& sweep : sweeps) {
    out.write_line({{"sweep",
                     {{"id", sweep.sweep_id},
                      {"name", sweep.name},
                      {"description_json", sweep.description_json}}}});
    ++summary.sweeps;
    for (const results::JobRecord& job : store.queue().jobs(sweep.sweep_id)) {
      json line = {{"job",
                    {{"sweep", sweep.sweep_id},
                     {"index", job.index},
                     {"repeat", job.repeat},
                     {"identity", job.identity},
                     {"scene_json", job.scene_json},
                     {"settle_key", job.settle_key},
                     {"parameters", pairs_json(store.queue().job_parameters(job.job_id))},
                     {"status", results::to_string(job.status)}}}};
      // A failed job's error is a finding too (a refused bed says what the rod holds); it
      // is for the reader: an import queues the job again, as without it.
      if (!job.error.empty()) line["job"]["error"] = job.error;
      out.write_line(line);
      ++summary.jobs;
      if (job.status != results::JobStatus::succeeded || written[job.identity]) continue;
      const auto output = store.results().job_output(job.job_id);
      if (!output) continue;
      out.write_line({{"result",
                       {{"identity", job.identity},
                        {"result_json", output->result_json},
                        {"scalars", pairs_json(output->scalars)},
                        {"wall_time_s", output->wall_time_s},
                        {"series", output->series}}}});
      written[job.identity] = true;
      ++summary.results;
    }
  }
  // The maps belong to no sweep: a whole store's export carries them all.
  for (std::int64_t after = 0; sweep_id == 0;) {
    const auto page = store.design_maps().maps_after(after, 100);
    if (page.empty()) break;
    for (const results::StoredMap& map : page) {
      out.write_line({{"map",
                       {{"identity", map.identity},
                        {"engine_version", map.engine_version},
                        {"map_json", map.map_json}}}});
      ++summary.maps;
    }
    after = page.back().map_id;
  }
  out.close();
  return summary;
}

ExportContents read_export(const std::string& file) {
  std::string text;
  try {
    GzFile in(file, "rb");
    text = in.read_all();
  } catch (const Error& e) {
    throw ImportRefused(e);  // the file, then the reason, as they are
  }
  return parse_file(file, text);
}

ImportSummary import_sweeps(results::Store& store, const ExportContents& parsed) {
  ImportSummary summary;
  summary.jobs = parsed.jobs;
  for (const auto& [id, sweep] : parsed.sweeps) {
    std::vector<results::NewJob> jobs;
    for (const ExportContents::Job& job : sweep.jobs) jobs.push_back(job.record);
    const std::int64_t sweep_id =
        store.queue().create_sweep(sweep.name, sweep.description_json, jobs);
    ++summary.sweeps;
    for (const results::JobRecord& listed : store.queue().jobs(sweep_id)) {
      // Read again: importing an earlier job may have made this one reused.
      const results::JobRecord job = store.queue().job(listed.job_id).value_or(listed);
      if (job.status == results::JobStatus::succeeded) {
        ++summary.already_there;
        continue;
      }
      const auto result = parsed.results.find(job.identity);
      if (result == parsed.results.end() || job.status != results::JobStatus::queued ||
          !store.queue().import_result(job.job_id, result->second)) {
        ++summary.left_queued;
        continue;
      }
      ++summary.results_written;
    }
  }
  for (const ExportContents::Map& map : parsed.maps) {
    const bool stored = store.design_maps().put(map.identity, map.engine_version, map.map_json).stored;
    ++(stored ? summary.maps_written : summary.maps_already_there);
  }
  return summary;
}

}  // namespace granudamp::sweeper
