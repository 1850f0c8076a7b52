#pragma once
// The field list: the one place that names what the results view shows. Each scene field
// is named by its dotted path, the word the scene file, a --set or an axis uses
// ("granules.mass_kg"); its column is the path with '.' -> '_' ("granules_mass_kg"). Each
// result quantity is named as in result.json and result_scalars ("transmissibility_dB"),
// which is also its column. results_view (results/schema.cpp), the swept-parameter
// columns of a job (sweeper/sweep.cpp) and the realised values an optimisation reads
// (sweeper/optimisation.cpp) are all made from this list; tests/field_list_test.cpp runs
// real scenes through the engine and checks every view column against its scene and
// result, so a renamed field breaks a test instead of silently emptying a column.
#include <span>
#include <string>
#include <string_view>

namespace granudamp::results::fields {

enum class ColumnType { real, integer };

// How results_view fills a scene field's column when the scene leaves the field to one of
// its alternatives (docs/scenes.md): not at all, with the quantity the engine realised
// (once the job has a result), or from the other excitation level, a = A (2 pi f)^2.
enum class Fallback { none, realised, from_amplitude, from_acceleration };

struct SceneField {
  std::string_view path;  // "granules.mass_kg"
  ColumnType type;
  Fallback fallback = Fallback::none;
  // The result quantity saying what the engine made of the field, where the scene may
  // leave it to an alternative ("granule_mass_kg"), or "".
  std::string_view realised_as = "";
  // from_amplitude / from_acceleration: the other excitation level's path.
  std::string_view alternative = "";
};

struct ResultField {
  std::string_view name;  // "transmissibility_dB"
  ColumnType type;
};

// In the view's column order: job_id, sweep_id, status, reused, the scene fields, the
// result quantities, wall_time_s.
std::span<const SceneField> scene_fields();
std::span<const ResultField> result_fields();

// The excitation frequency, which the conversion between the two excitation levels reads.
constexpr std::string_view kFrequencyPath = "excitation.frequency_Hz";

// The scene field at `path`, or nullptr.
const SceneField* scene_field(std::string_view path);

// The column of a scene path: '.' -> '_'.
std::string column_of(std::string_view path);

// CREATE VIEW results_view AS ..., made from the lists above.
std::string results_view_sql();

}  // namespace granudamp::results::fields
