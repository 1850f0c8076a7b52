#pragma once
// Export and import of sweeps (docs/results.md "Export and import"): a portable file of
// JSON lines holding sweeps' descriptions, their jobs (identity, canonical scene, swept
// parameters) and the results and series of the succeeded ones, and the store's design
// maps (docs/design-curves.md "Stored maps"), gzip-compressed when its name ends in .gz.
// An imported job or map keeps its identity, so a later sweep or characterisation reuses
// it exactly as it would one computed in that store.
#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/error.hpp"
#include "results/store.hpp"

namespace granudamp::sweeper {

// The file format's own version; a reader refuses files with a higher one.
inline constexpr int kExportFormatVersion = 1;

// A file that cannot be imported: unreadable, malformed (line and field named), damaged
// (an identity that is not its scene's), or written by a newer engine, schema or format.
// Nothing has been written to the store when this is thrown.
class ImportRefused : public Error {
 public:
  explicit ImportRefused(const std::string& message, std::string accepted = "")
      : Error(ErrorKind::refused, "", message, std::move(accepted)) {}
  // The refusal of a line, its fields (an outer one naming the line, then the cause's) as
  // they are.
  explicit ImportRefused(const Error& e) : Error(e) {}
};

struct ExportSummary {
  int sweeps = 0, jobs = 0, results = 0, maps = 0;
};

// Writes sweep `sweep_id` (0: every sweep, and every design map) of `store` to `file`
// ("-": standard output). Throws Error: kind failed for a file that cannot be written (the
// file, then the reason), refused for a sweep that is not there.
ExportSummary export_sweeps(results::Store& store, std::int64_t sweep_id, const std::string& file);

struct ImportSummary {
  int sweeps = 0;           // sweeps created or found again (an import of the same file twice
                            // resumes the sweeps it made the first time)
  int jobs = 0;             // jobs in the file
  int results_written = 0;  // results stored from the file
  int already_there = 0;    // jobs with a result already: the store had one for their identity,
                            // or an earlier job of the file with the same identity gave it
  int left_queued = 0;      // jobs without a result in the file (queued or failed there)
  int maps_written = 0;     // design maps stored from the file
  int maps_already_there = 0;  // design maps whose identity the store had
};

// An export file read and checked in full, ready to load.
struct ExportContents {
  struct Job {
    int index = 0;
    results::NewJob record;
  };
  struct Sweep {
    std::string name, description_json;
    std::vector<Job> jobs;  // in index order
  };
  std::map<std::int64_t, Sweep> sweeps;               // by the exporting store's sweep id
  std::map<std::string, results::JobOutput> results;  // by job identity
  int jobs = 0;
  struct Map {
    std::string identity, engine_version, map_json;
  };
  std::vector<Map> maps;  // in the file's order, each identity checked against its document
};

// Reads and checks the whole file (ImportRefused), touching no store.
ExportContents read_export(const std::string& file);
// Loads checked contents into `store`: each sweep created (or found again: importing a
// file twice resumes the sweeps the first import made), each of its queued jobs whose
// identity has a result given that result. Jobs without one stay queued, to run there.
// Each map is stored under its identity unless the store has one with it.
ImportSummary import_sweeps(results::Store& store, const ExportContents& contents);

// "granudamp-engine 0.1.0" -> whether `version` is newer than this build's kEngineVersion.
// Throws ImportRefused for text that is not an engine version.
bool engine_is_newer(const std::string& version);

}  // namespace granudamp::sweeper
