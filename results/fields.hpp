#pragma once
// The field list: the one place that names what the results view shows. Each scene field
// is named by its dotted path, the word the scene file, a --set or an axis uses
// ("granules.mass_kg"); its column is the path with '.' -> '_' ("granules_mass_kg"). Each
// result quantity is named as in result.json and result_scalars ("transmissibility_dB"),
// which is also its column. results_view (results/schema.cpp), the swept-parameter
// columns of a job (sweeper/sweeps/sweep.cpp) and the realised values an optimisation reads
// (sweeper/optimise/optimisation.cpp) are all made from this list, and so are the quantities one
// field is derived from another by (add_derived: the one place they are computed; the
// view and the results table only read what it recorded); tests/field_list_test.cpp runs
// real scenes through the engine and checks every view column against its scene and
// result, so a renamed field breaks a test instead of silently emptying a column.
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace granudamp::results::fields {

enum class ColumnType { real, integer };

// How a scene field's column is filled when the scene leaves the field to one of its
// alternatives (docs/scenes.md): not at all, with the quantity the engine realised (once
// the job has a result), or derived from another field when the job is queued (the other
// excitation level: a = A (2 pi f)^2, add_derived).
enum class Fallback { none, realised, derived };

struct SceneField {
  std::string_view path;  // "granules.mass_kg"
  ColumnType type;
  Fallback fallback = Fallback::none;
  // The result quantity saying what the engine made of the field, where the scene may
  // leave it to an alternative ("granule_mass_kg"), or "".
  std::string_view realised_as = "";
  // derived: the field it is derived from ("excitation.amplitude_m"), and how, given that
  // field's value and the excitation frequency.
  std::string_view alternative = "";
  double (*derive)(double alternative_value, double frequency_Hz) = nullptr;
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

// Adds to a job's recorded values (path -> value, what the sweeper puts in job_parameters)
// each derived field they lack, where they have its alternative and the frequency.
void add_derived(std::vector<std::pair<std::string, double>>& values);

// A result's warnings (the JSON array results.warnings of the results row `r`) as the
// tables show them: one text joined by "; ", NULL when there are none. The view and the
// store's reader (store_sweep_columns.cpp) both select this expression.
std::string_view warnings_sql();

// CREATE VIEW results_view AS ..., made from the lists above: the scene fields read from
// job_parameters (REAL, cast where the list says integer), a realised fallback from the
// result's scalars; no quantity is computed in SQL.
std::string results_view_sql();

}  // namespace granudamp::results::fields
