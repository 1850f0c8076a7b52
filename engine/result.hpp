#pragma once
// What a run returns. Field names are those of result.json (see docs/results.md).
#include <optional>
#include <string>
#include <vector>

#include "scene.hpp"

namespace granudamp {

// Energy bookkeeping over the whole run (docs/model.md "Contacts"): every term is measured on
// its own, so the balance error is a real check of the integration, not an identity.
struct EnergyBudget {
  double work_by_link_J = 0;          // work the moving walls did on the granules
  double work_by_gravity_J = 0;       // minus the change of potential energy
  double dissipated_normal_J = 0;     // normal (Tsuji) damping
  double dissipated_friction_J = 0;   // sliding friction and tangential damping
  double dissipated_rolling_J = 0;    // rolling resistance
  double kinetic_initial_J = 0, kinetic_final_J = 0;  // translational + rotational
  double elastic_initial_J = 0, elastic_final_J = 0;  // normal Hertz + tangential springs
  // |in - dissipated - change stored| / max(in, dissipated, stored terms)
  double relative_balance_error = 0;
};

struct RunStats {
  double time_step_s = 0;
  double stability_bound_s = 0;
  bool time_step_auto = false;
  long steps = 0;
  double simulated_time_s = 0;
  double wall_time_s = 0;
  double particle_steps_per_s = 0;
  int threads = 1;
  long neighbour_rebuilds = 0;
  // The engine steps a checkpoint had done when this run resumed from it (0: the run
  // went from its first step); the steps above it are the ones this process ran.
  long resumed_at_step = 0;
  Effects effects;  // what was actually simulated
  std::vector<std::string> warnings;
  std::string engine_version = kEngineVersion;
};

struct ParticleState {
  Vec3 position_m, velocity_m_s, angular_velocity_rad_s;
};

// One contact event: from first touch to separation. wall < 0 for particle-particle.
struct ContactEvent {
  int a = -1, b = -1, wall = -1;
  double start_s = 0;
  double peak_overlap_m = 0;
  double peak_normal_force_N = 0;
  double duration_s = 0;
  bool ended = false;  // false: still in contact when the run stopped
};

struct ParticleResult {
  std::vector<ParticleState> particles;
  std::vector<ContactEvent> contacts;
  EnergyBudget energy;
  RunStats stats;
};

struct SeriesSample {
  double t_s, z1_m, z2_m, floor_force_N, ceiling_force_N, wall_force_N;
};

struct SettleReport {
  bool performed = false;
  double settle_time_s = 0;
  bool criterion_met = false;
  double kinetic_energy_per_granule_J = 0;
  double threshold_J = 0;
  long steps = 0;
  std::string source;  // "lattice", "random" or the packing file
  // What the settled bed is, measured at the end of settling (docs/model.md "A pressed
  // bed"): granule volume over the bore's volume up to the ceiling end cap; granule-granule
  // contacts per granule (walls not counted); the largest overlap over the diameter (walls
  // included); the axial force the bed pushes each end cap out with.
  double solid_fraction = 0, coordination_number = 0, largest_overlap_fraction = 0;
  double floor_force_N = 0, ceiling_force_N = 0;
  // Where the ceiling end cap stands (a pressed bed's cap is pressed in to it and held);
  // 0 in a bed stored before it was recorded: at the link's length.
  double ceiling_z_m = 0;
  // A pressed bed's cap has stopped (home with its preload) and is held there: a settling
  // resumed from a checkpoint goes on holding it.
  bool end_cap_held = false;
  // The press's servo while it runs (its averaged force and how long it has held it), so
  // that a settling resumed from a checkpoint presses on exactly as it would have.
  double press_force_N = 0, press_stood_s = 0;
  long end_cap_held_at_step = 0;  // the settle step from which the cap stands bolted
};

// Axial force amplitude (N) the granules exert on each part of the link at the drive
// frequency, from a sinusoid fit over the measurement window.
struct ForceAmplitudes {
  double floor_N = 0, ceiling_N = 0, wall_N = 0, total_N = 0;
};

// Why and when the excitation ended (numerics.stop): "steady" (the stop rule met at
// time_s), "duration" (numerics.duration_s ran out) or "closed-form" (no granules, no
// DEM run: time_s 0).
struct StopReport {
  std::string reason = "duration";
  double time_s = 0;
};

// The error bar of the damping effect (engine/uncertainty.hpp): a combined standard
// uncertainty and the terms it is made of, each in dB of damping effect.
struct Uncertainty {
  double damping_effect_dB = 0;
  double transmissibility_dB = 0;  // the same: T = the bare closed form - D
  std::optional<double> drift_dB;    // |level of the last window - the one before|; empty:
                                     // fewer than 16 samples
  double drift_window_s = 0;         // the windows' length: steady_state_cycles cycles, or
                                     // half the excitation where two of those do not fit
  bool drift_over_halves = false;    // the excitation's two halves stood in for the windows
  std::optional<double> setting_dB;  // the table's bound / sqrt(3); empty: no measured
                                     // setting is as fine as this run's
  std::string setting;               // the measured setting behind setting_dB
  double seed_scatter_dB = 0;
  std::string seed_scatter_source;
};

struct DamperResult {
  std::string model;  // link model name
  double frequency_Hz = 0;
  double excitation_amplitude_m = 0;
  double link_amplitude_m = 0;
  double transmissibility_dB = 0;
  double bare_transmissibility_dB = 0;
  double damping_effect_dB = 0;
  // Mass and dissipation (engine/rigid_mass.hpp): the closed form with the bed moving
  // rigidly with the link, its effect, and what the granules add beyond dead mass.
  double rigid_mass_transmissibility_dB = 0;
  double rigid_mass_damping_effect_dB = 0;
  double dissipative_damping_effect_dB = 0;
  int granule_count = 0;
  double granule_mass_kg = 0;
  bool steady_state_reached = false;
  std::optional<double> steady_state_time_s;
  double measurement_window_s = 0;
  StopReport stop;
  ForceAmplitudes contact_force_amplitude_N;
  // The damping effect's error bar; empty on the rig (prescribed model: no transmissibility).
  std::optional<Uncertainty> uncertainty;
  // prescribed model: what a shaker rig measures
  std::optional<double> apparent_mass_kg;
  std::optional<double> apparent_mass_phase_deg;
  std::optional<double> dissipated_power_W;
  // |M over the measurement window - M over the window before it| (kg): the apparent
  // mass's window-to-window spread; empty where the run holds only one window.
  std::optional<double> apparent_mass_spread_kg;
  bool closed_form = false;  // no granules: answered by the closed form, no DEM
  SettleReport settle;
  EnergyBudget energy;
  RunStats stats;
  std::vector<SeriesSample> series;
};

}  // namespace granudamp
