#include "results/fields.hpp"

#include <array>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

namespace granudamp::results::fields {
namespace {

// The excitation levels from each other (docs/model.md "Excitation"): a = A w^2 with
// w = 2 pi f. The engine makes the same conversion when it runs a job and reports the
// amplitude it used (excitation_amplitude_m); tests/field_list_test.cpp holds the two to
// each other.
double angular_frequency_rad_s(double frequency_Hz) {
  return 2 * std::numbers::pi * frequency_Hz;
}
double acceleration_from_amplitude(double amplitude_m, double frequency_Hz) {
  const double w = angular_frequency_rad_s(frequency_Hz);
  return amplitude_m * w * w;
}
double amplitude_from_acceleration(double acceleration_m_s2, double frequency_Hz) {
  const double w = angular_frequency_rad_s(frequency_Hz);
  return acceleration_m_s2 / (w * w);
}

// The fields the results view always shows (mass, fill ratio, acceleration, frequency,
// length, the two friction coefficients, diameter, seed), where the scene has them.
constexpr std::array<SceneField, 11> kSceneFields = {{
    {"granules.mass_kg", ColumnType::real, Fallback::realised, "granule_mass_kg"},
    {"granules.fill_ratio", ColumnType::real},
    {"granules.count", ColumnType::integer, Fallback::realised, "granule_count"},
    {"excitation.acceleration_m_s2", ColumnType::real, Fallback::derived, "",
     "excitation.amplitude_m", acceleration_from_amplitude},
    {"excitation.amplitude_m", ColumnType::real, Fallback::derived, "excitation_amplitude_m",
     "excitation.acceleration_m_s2", amplitude_from_acceleration},
    {kFrequencyPath, ColumnType::real},
    {"link.length_m", ColumnType::real},
    {"granules.friction_wall", ColumnType::real},
    {"granules.friction_granule", ColumnType::real},
    {"granules.diameter_m", ColumnType::real},
    {"numerics.seed", ColumnType::integer},
}};

// The figures of a result (result_scalars), after the scene fields.
constexpr std::array<ResultField, 9> kResultFields = {{
    {"transmissibility_dB", ColumnType::real},
    {"transmissibility_uncertainty_dB", ColumnType::real},
    {"bare_transmissibility_dB", ColumnType::real},
    {"damping_effect_dB", ColumnType::real},
    {"damping_effect_uncertainty_dB", ColumnType::real},
    {"rigid_mass_transmissibility_dB", ColumnType::real},
    {"rigid_mass_damping_effect_dB", ColumnType::real},
    {"dissipative_damping_effect_dB", ColumnType::real},
    {"steps", ColumnType::integer},
}};

std::string scene_value(const SceneField& f) {
  const std::string value = "(SELECT value FROM job_parameters WHERE job_id = j.id AND path = '" +
                            std::string(f.path) + "')";
  return f.type == ColumnType::integer ? "CAST(" + value + " AS INTEGER)" : value;
}

std::string result_value(std::string_view name, ColumnType type) {
  const std::string value =
      "(SELECT value FROM result_scalars WHERE job_id = j.source_id AND name = '" +
      std::string(name) + "')";
  return type == ColumnType::integer ? "CAST(" + value + " AS INTEGER)" : value;
}

std::string scene_column(const SceneField& f) {
  if (f.fallback != Fallback::realised) return scene_value(f);
  return "COALESCE(" + scene_value(f) + ", " + result_value(f.realised_as, f.type) + ")";
}

}  // namespace

std::string_view warnings_sql() {
  return "(SELECT group_concat(w.value, '; ') FROM json_each(r.warnings) AS w)";
}

std::span<const SceneField> scene_fields() {
  return kSceneFields;
}
std::span<const ResultField> result_fields() {
  return kResultFields;
}

const SceneField* scene_field(std::string_view path) {
  for (const SceneField& f : kSceneFields) {
    if (f.path == path) return &f;
  }
  return nullptr;
}

std::string column_of(std::string_view path) {
  std::string column(path);
  for (char& c : column) {
    if (c == '.') c = '_';
  }
  return column;
}

void add_derived(std::vector<std::pair<std::string, double>>& values) {
  const auto value_of = [&values](std::string_view path) -> const double* {
    for (const auto& [p, v] : values) {
      if (p == path) return &v;
    }
    return nullptr;
  };
  const double* frequency_Hz = value_of(kFrequencyPath);
  if (frequency_Hz == nullptr) return;
  const double f = *frequency_Hz;  // values may grow below
  for (const SceneField& field : kSceneFields) {
    if (field.fallback != Fallback::derived || value_of(field.path)) continue;
    if (const double* from = value_of(field.alternative)) {
      const double derived = field.derive(*from, f);
      values.emplace_back(std::string(field.path), derived);
    }
  }
}

std::string results_view_sql() {
  // Parameters come from job_parameters, where the sweeper records every field of the
  // list the job's scene has (and add_derived the derived ones), swept or not, queued or
  // done; a reused job shows its source's figures.
  std::string sql =
      "CREATE VIEW results_view AS\nSELECT\n  j.id AS job_id,\n  j.sweep_id,\n"
      "  j.status,\n  j.reused,\n";
  for (const SceneField& f : kSceneFields) {
    sql += "  " + scene_column(f) + " AS " + column_of(f.path) + ",\n";
  }
  for (const ResultField& f : kResultFields) {
    sql += "  " + result_value(f.name, f.type) + " AS " + std::string(f.name) + ",\n";
  }
  sql += "  r.wall_time_s,\n  " + std::string(warnings_sql()) + " AS warnings\n";
  sql +=
      "FROM (SELECT *, COALESCE(reused_from, id) AS source_id FROM jobs) AS j\n"
      "LEFT JOIN results AS r ON r.job_id = j.source_id;\n";
  return sql;
}

}  // namespace granudamp::results::fields
