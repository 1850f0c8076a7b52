#pragma once
// Sweep descriptions (schemas/sweep.schema.json) and their expansion into jobs
// (docs/sweeps.md). Everything wrong with a description is found by load_sweep /
// parse_sweep, before anything is queued: a granudamp::Error whose pointer is into the
// sweep description (e.g. /axes/1/path) and whose message says what would be accepted.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "engine/error.hpp"
#include "engine/io/scene_json.hpp"
#include "engine/scene.hpp"
#include "results/store.hpp"
#include "sweeper/sweeps/description_json.hpp"

namespace granudamp::sweeper {

inline constexpr int kDefaultMaxJobs = 10000;
// The largest max_jobs a description may ask for (schemas/sweep.schema.json says the same);
// also the bound on repeats and on an axis's num.
inline constexpr int kMaxJobsLimit = 1000000;

// The kinds of fault in a description, for callers that answer each differently (the
// HTTP API: 400, 413 and 422). Every other Error from parse_sweep is a well-formed
// description that cannot run (an axis on a text field, a job the engine would refuse).
//
// Malformed JSON, or a document that breaks the schema.
// Both are Errors of their kind (ErrorKind::invalid_document, too_many_jobs); a caller may
// catch the type or read the kind.
class InvalidDescription : public Error {
 public:
  InvalidDescription(std::string pointer, const std::string& message, std::string accepted = "")
      : Error(ErrorKind::invalid_document, std::move(pointer), message, std::move(accepted)) {}
  explicit InvalidDescription(std::vector<ErrorField> fields)
      : Error(ErrorKind::invalid_document, std::move(fields)) {}
};
// More jobs than the limit (max_jobs, or kDefaultMaxJobs).
class TooManyJobs : public Error {
 public:
  TooManyJobs(std::string pointer, const std::string& message, std::string accepted = "")
      : Error(ErrorKind::too_many_jobs, std::move(pointer), message, std::move(accepted)) {}
};

enum class Combine { grid, zip };

struct Axis {
  std::string path;            // as written: "granules.mass_kg"
  std::string pointer;         // "/granules/mass_kg"
  std::vector<double> values;  // in order; ranges already laid out
};

// A checked description, ready to expand.
struct Sweep {
  std::string name;
  // The base scene, read and parsed once (every job is loaded from it): a file's
  // (relative packing files resolve against its directory) or the inline scene.
  io::SceneDocument scene;
  std::filesystem::path scene_file;  // the file it was read from; "" for an inline scene
  std::vector<io::Override> set;  // the description's "set", applied to every job first
  std::vector<Axis> axes;
  Combine combine = Combine::grid;
  int repeats = 1;
  int max_jobs = kDefaultMaxJobs;
  // The stored design map every job is answered from instead of a DEM run (0: none;
  // sweeper/design_curves/fast_path.hpp, docs/design-curves.md "The fast path"). Such a
  // sweep's axes are only of the link and the excitation, and it has one repeat.
  std::int64_t design_map = 0;
  // "design_map": "auto": answered from a stored map of its bed whose measured error fits
  // its scene's numerics.accuracy_dB where there is one, else run as DEM.
  bool design_map_auto = false;
  std::size_t job_count = 0;
  // What the store compares to resume: name, the base scene after `set` in canonical
  // form, axes laid out, combine and repeats. Editing the scene file changes it.
  std::string description_json;
  // The description as written, with a scene file's document put inline: what a server,
  // which reads no file a client names, takes (granudamp sweep --server).
  std::string inline_json;
};

// Reads and checks a sweep file; a relative "scene" path is relative to its directory.
// `most_jobs` as for parse_sweep (the command line's --max-jobs).
Sweep load_sweep(const std::filesystem::path& file, int most_jobs = kMaxJobsLimit);
// The same from JSON text; a relative "scene" path is relative to `base_dir`; `origin`
// names the text in messages. `most_jobs` is the caller's own cap (a server's): a
// max_jobs above it, or a sweep over it, is TooManyJobs, counted before any job is made.
Sweep parse_sweep(std::string_view json_text, const std::filesystem::path& base_dir,
                  std::string_view origin = "sweep", int most_jobs = kMaxJobsLimit);
// The same from a document parsed already (a request body the server read once).
Sweep parse_sweep(const DescriptionJson& parsed, const std::filesystem::path& base_dir,
                  int most_jobs = kMaxJobsLimit);

// One job: a complete scene and what the store keeps of it.
struct Job {
  Scene scene;
  results::NewJob record;  // identity, canonical scene JSON, settle key, parameters, repeat
};

// The jobs in their fixed order: grid with the last axis fastest (or zipped), each point's
// repeats side by side. The same Sweep always gives the same jobs in the same order.
std::vector<Job> expand(const Sweep& sweep);

// The fields a sweep answered from a design map may sweep (pointers): the link's mass,
// stiffness, damping and model, and the excitation. Everything else is of the bed (another
// map) or of the numerics (no part in a closed form).
const std::vector<std::string>& design_curve_fields();
bool is_design_curve_field(const std::string& pointer);
// Error (refused) at `at` unless `pointer` is one of design_curve_fields(); `path` is the
// field as the description wrote it, `map` the map that answers ("design map 3").
void check_design_curve_field(const std::string& pointer, const std::string& path,
                              const std::string& at, const std::string& map);

// `e`, an Error at a pointer into job j's scene, as the sweep's own: at the axis, the `set`
// entry or the base scene field that set that field, naming the job and its point, with
// `what` ("cannot run; nothing was queued") after them. check_runnable's blame, shared
// with the jobs a design map answers.
Error blamed_on_sweep(const Sweep& sweep, const std::vector<Job>& jobs, std::size_t j,
                      const Error& e, const std::string& what);

// What the engine would refuse before a job's first step (granules that do not fit, a
// time step above the stability bound; engine check_runnable), for every job, so that a
// sweep with such a job is refused before anything is queued. The Error points at the
// axis, the `set` entry or the base scene field that is to blame.
void check_runnable(const Sweep& sweep, const std::vector<Job>& jobs);

// Hex SHA-256 (results::sha256_hex) of canonical_json + "\n" + kEngineVersion: equal for
// equal scenes, and a new engine version never reuses an old result.
std::string job_identity(const std::string& canonical_scene_json);
// The identity of what settling depends on (engine settle_inputs()), for sharing one
// settled bed among jobs; "" where nothing is settled (no granules, a packing file, a
// particle scene).
std::string settle_key(const Scene& scene);

// "granules.mass_kg" for "/granules/mass_kg": the dotted form the results columns use.
std::string dotted_path(const std::string& pointer);

// Shared with the optimisation descriptions (optimisation.cpp):
// The JSON a number is handed to the scene loader as: an integral value as an integer (so
// that integer fields such as granules.count accept it), any other as the double.
nlohmann::json value_json(double value);
// value_json as text, for messages: the shortest text that reads back to the same double.
std::string value_text(double value);
// The override that sets the field `path` (dotted or a pointer, already resolved to
// `pointer`) to the number `value`: an axis's point, a design variable's value.
io::Override number_override(const std::string& path, const std::string& pointer, double value);

}  // namespace granudamp::sweeper
