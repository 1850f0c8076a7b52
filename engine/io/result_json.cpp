#include "engine/io/result_json.hpp"

#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>
#include <ostream>

#include "engine/error.hpp"
#include "engine/io/json_fields.hpp"

namespace granudamp::io {
namespace {

using nlohmann::json;

// JSON has no NaN or infinity (nlohmann would quietly write null), and a result with one
// is a failed run, not a number to store: the whole result is refused, naming the field.
void require_finite(const json& value, const std::string& pointer) {
  if (value.is_number_float() && !std::isfinite(value.get<double>())) {
    throw Error(ErrorKind::failed, "", "the result's " + pointer + " is " +
                        (std::isnan(value.get<double>()) ? "NaN" : "infinite") +
                        ": the run diverged or a fit failed, so there is no result to write");
  }
  if (value.is_object()) {
    for (const auto& [name, member] : value.items()) require_finite(member, pointer + "/" + name);
  } else if (value.is_array()) {
    for (std::size_t i = 0; i < value.size(); ++i) {
      require_finite(value[i], pointer + "/" + std::to_string(i));
    }
  }
}

json vec3(const Vec3& v) {
  return json::array({v.x(), v.y(), v.z()});
}

json energy_json(const EnergyBudget& e) {
  return {{"work_by_link_J", e.work_by_link_J},
          {"work_by_gravity_J", e.work_by_gravity_J},
          {"dissipated_normal_J", e.dissipated_normal_J},
          {"dissipated_friction_J", e.dissipated_friction_J},
          {"dissipated_rolling_J", e.dissipated_rolling_J},
          {"kinetic_initial_J", e.kinetic_initial_J},
          {"kinetic_final_J", e.kinetic_final_J},
          {"elastic_initial_J", e.elastic_initial_J},
          {"elastic_final_J", e.elastic_final_J},
          {"relative_balance_error", e.relative_balance_error}};
}

// The run statistics sit at the top level of result.json, beside the physics.
void add_stats(json& out, const RunStats& s) {
  out["time_step_s"] = s.time_step_s;
  out["stability_bound_s"] = s.stability_bound_s;
  out["time_step_auto"] = s.time_step_auto;
  out["steps"] = s.steps;
  out["simulated_time_s"] = s.simulated_time_s;
  out["wall_time_s"] = s.wall_time_s;
  out["particle_steps_per_s"] = s.particle_steps_per_s;
  out["threads"] = s.threads;
  out["neighbour_rebuilds"] = s.neighbour_rebuilds;
  out["resumed_at_step"] = s.resumed_at_step;
  out["effects"] = effects_to_json(s.effects);
  out["warnings"] = s.warnings;
  out["engine_version"] = s.engine_version;
}

json checked(json result) {
  require_finite(result, "");
  return result;
}

}  // namespace

nlohmann::json result_to_json(const DamperResult& r) {
  json out = {
      {"model", r.model},
      {"frequency_Hz", r.frequency_Hz},
      {"excitation_amplitude_m", r.excitation_amplitude_m},
      {"link_amplitude_m", r.link_amplitude_m},
      {"transmissibility_dB", r.transmissibility_dB},
      {"bare_transmissibility_dB", r.bare_transmissibility_dB},
      {"damping_effect_dB", r.damping_effect_dB},
      {"rigid_mass_transmissibility_dB", r.rigid_mass_transmissibility_dB},
      {"rigid_mass_damping_effect_dB", r.rigid_mass_damping_effect_dB},
      {"dissipative_damping_effect_dB", r.dissipative_damping_effect_dB},
      {"granule_count", r.granule_count},
      {"granule_mass_kg", r.granule_mass_kg},
      {"stop", {{"reason", r.stop.reason}, {"time_s", r.stop.time_s}}},
      {"steady_state",
       {{"reached", r.steady_state_reached},
        {"time_s", r.steady_state_time_s ? json(*r.steady_state_time_s) : json(nullptr)}}},
      {"measurement_window_s", r.measurement_window_s},
      {"contact_force_amplitude_N",
       {{"floor", r.contact_force_amplitude_N.floor_N},
        {"ceiling", r.contact_force_amplitude_N.ceiling_N},
        {"wall", r.contact_force_amplitude_N.wall_N},
        {"total", r.contact_force_amplitude_N.total_N}}},
      {"closed_form", r.closed_form},
      {"settle",
       {{"performed", r.settle.performed},
        {"settle_time_s", r.settle.settle_time_s},
        {"criterion_met", r.settle.criterion_met},
        {"kinetic_energy_per_granule_J", r.settle.kinetic_energy_per_granule_J},
        {"threshold_J", r.settle.threshold_J},
        {"steps", r.settle.steps},
        {"source", r.settle.source},
        {"solid_fraction", r.settle.solid_fraction},
        {"coordination_number", r.settle.coordination_number},
        {"largest_overlap_fraction", r.settle.largest_overlap_fraction},
        {"end_cap_force_N",
         {{"floor", r.settle.floor_force_N},
          {"ceiling", r.settle.ceiling_force_N},
          {"mean", 0.5 * (r.settle.floor_force_N + r.settle.ceiling_force_N)}}},
        {"ceiling_z_m", r.settle.ceiling_z_m}}},
      {"energy", energy_json(r.energy)},
  };
  // What a shaker rig measures: only the prescribed model has these.
  if (r.apparent_mass_kg) out["apparent_mass_kg"] = *r.apparent_mass_kg;
  if (r.apparent_mass_phase_deg) out["apparent_mass_phase_deg"] = *r.apparent_mass_phase_deg;
  if (r.apparent_mass_spread_kg) out["apparent_mass_spread_kg"] = *r.apparent_mass_spread_kg;
  if (r.dissipated_power_W) out["dissipated_power_W"] = *r.dissipated_power_W;
  if (r.uncertainty) {
    // The error bar (engine/uncertainty.hpp; docs/results.md "The error bar"): u beside the
    // two figures it belongs to, and its terms (null: a term not measured).
    const Uncertainty& u = *r.uncertainty;
    const auto optional = [](const std::optional<double>& v) { return v ? json(*v) : json(nullptr); };
    out["damping_effect_uncertainty_dB"] = u.damping_effect_dB;
    out["transmissibility_uncertainty_dB"] = u.transmissibility_dB;
    out["uncertainty"] = {{"drift_dB", optional(u.drift_dB)},
                          {"drift_window_s", u.drift_window_s},
                          {"drift_over_halves", u.drift_over_halves},
                          {"setting_dB", optional(u.setting_dB)},
                          {"setting", u.setting},
                          {"seed_scatter_dB", u.seed_scatter_dB},
                          {"seed_scatter_source", u.seed_scatter_source}};
  }
  add_stats(out, r.stats);
  return checked(std::move(out));
}

nlohmann::json result_to_json(const ParticleResult& r) {
  json particles = json::array();
  for (const ParticleState& p : r.particles) {
    particles.push_back({{"position_m", vec3(p.position_m)},
                         {"velocity_m_s", vec3(p.velocity_m_s)},
                         {"angular_velocity_rad_s", vec3(p.angular_velocity_rad_s)}});
  }
  json contacts = json::array();
  for (const ContactEvent& c : r.contacts) {
    json contact = {{"a", c.a},
                    {"peak_overlap_m", c.peak_overlap_m},
                    {"peak_normal_force_N", c.peak_normal_force_N},
                    {"duration_s", c.duration_s},
                    {"start_s", c.start_s},
                    {"ended", c.ended}};
    if (c.wall >= 0) {
      contact["wall"] = c.wall;
    } else {
      contact["b"] = c.b;
    }
    contacts.push_back(std::move(contact));
  }
  json out = {{"particles", std::move(particles)},
              {"contacts", std::move(contacts)},
              {"energy", energy_json(r.energy)}};
  add_stats(out, r.stats);
  return checked(std::move(out));
}

void write_series_csv(std::ostream& out, const std::vector<SeriesSample>& series) {
  constexpr const char* kColumns[] = {
      "t_s", "z1_m", "z2_m", "floor_force_N", "ceiling_force_N", "wall_force_N"};
  for (const char* column : kColumns) out << column << (column == kColumns[5] ? "\n" : ",");
  char buffer[32];
  for (std::size_t i = 0; i < series.size(); ++i) {
    const SeriesSample& s = series[i];
    const double row[] = {s.t_s,         s.z1_m, s.z2_m, s.floor_force_N, s.ceiling_force_N,
                          s.wall_force_N};
    for (std::size_t column = 0; column < std::size(row); ++column) {
      if (!std::isfinite(row[column])) {
        throw Error(ErrorKind::failed, "", "series sample " + std::to_string(i) + " has a non-finite " +
                            kColumns[column] +
                            ": the run diverged, so there is no series to write");
      }
      const auto end = std::to_chars(buffer, buffer + sizeof buffer, row[column]).ptr;
      out.write(buffer, end - buffer);
      out.put(column + 1 == std::size(row) ? '\n' : ',');
    }
  }
}

}  // namespace granudamp::io
