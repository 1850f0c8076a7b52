#include "results/fields.hpp"

#include <array>
#include <cstdio>
#include <numbers>

namespace granudamp::results::fields {
namespace {

// The fields the results view always shows (mass, fill ratio, acceleration, frequency,
// length, the two friction coefficients, diameter, seed), where the scene has them.
constexpr std::array<SceneField, 11> kSceneFields = {{
    {"granules.mass_kg", ColumnType::real, Fallback::realised, "granule_mass_kg"},
    {"granules.fill_ratio", ColumnType::real},
    {"granules.count", ColumnType::integer, Fallback::realised, "granule_count"},
    {"excitation.acceleration_m_s2", ColumnType::real, Fallback::from_amplitude, "",
     "excitation.amplitude_m"},
    {"excitation.amplitude_m", ColumnType::real, Fallback::from_acceleration,
     "excitation_amplitude_m", "excitation.acceleration_m_s2"},
    {kFrequencyPath, ColumnType::real},
    {"link.length_m", ColumnType::real},
    {"granules.friction_wall", ColumnType::real},
    {"granules.friction_granule", ColumnType::real},
    {"granules.diameter_m", ColumnType::real},
    {"numerics.seed", ColumnType::integer},
}};

// The figures of a result (result_scalars), after the scene fields.
constexpr std::array<ResultField, 7> kResultFields = {{
    {"transmissibility_dB", ColumnType::real},
    {"bare_transmissibility_dB", ColumnType::real},
    {"damping_effect_dB", ColumnType::real},
    {"rigid_mass_transmissibility_dB", ColumnType::real},
    {"rigid_mass_damping_effect_dB", ColumnType::real},
    {"dissipative_damping_effect_dB", ColumnType::real},
    {"steps", ColumnType::integer},
}};

std::string scene_value(std::string_view path) {
  return "json_extract(j.scene_json, '$." + std::string(path) + "')";
}

std::string result_value(std::string_view name, ColumnType type) {
  const std::string value =
      "(SELECT value FROM result_scalars WHERE job_id = j.source_id AND name = '" +
      std::string(name) + "')";
  return type == ColumnType::integer ? "CAST(" + value + " AS INTEGER)" : value;
}

// The angular frequency 2 pi f of the job's excitation, in SQL.
std::string angular_frequency() {
  // Appended piece by piece: GCC 12 warns falsely (-Wrestrict) on "(" + std::string.
  char two_pi[32];
  std::snprintf(two_pi, sizeof two_pi, "%.17g", 2 * std::numbers::pi);
  std::string w = "(";
  w.append(two_pi).append(" * ").append(scene_value(kFrequencyPath)).append(")");
  return w;
}

std::string scene_column(const SceneField& f) {
  const std::string value = scene_value(f.path);
  const std::string w = angular_frequency();
  switch (f.fallback) {
    case Fallback::none:
      return value;
    case Fallback::realised:
      return "COALESCE(" + value + ", " + result_value(f.realised_as, f.type) + ")";
    case Fallback::from_amplitude:  // a = A w^2
      return "COALESCE(" + value + ", " + scene_value(f.alternative) + " * " + w + " * " + w + ")";
    case Fallback::from_acceleration:  // A = a / w^2
      return "COALESCE(" + value + ", " + scene_value(f.alternative) + " / " + w + " / " + w + ")";
  }
  return value;
}

}  // namespace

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

std::string results_view_sql() {
  // Parameters come from the job's scene, so they exist for every job, swept or not,
  // queued or done; a reused job shows its source's figures.
  std::string sql =
      "CREATE VIEW results_view AS\nSELECT\n  j.id AS job_id,\n  j.sweep_id,\n"
      "  j.status,\n  j.reused,\n";
  for (const SceneField& f : kSceneFields) {
    sql += "  " + scene_column(f) + " AS " + column_of(f.path) + ",\n";
  }
  for (const ResultField& f : kResultFields) {
    sql += "  " + result_value(f.name, f.type) + " AS " + std::string(f.name) + ",\n";
  }
  sql +=
      "  r.wall_time_s\n"
      "FROM (SELECT *, COALESCE(reused_from, id) AS source_id FROM jobs) AS j\n"
      "LEFT JOIN results AS r ON r.job_id = j.source_id;\n";
  return sql;
}

}  // namespace granudamp::results::fields
