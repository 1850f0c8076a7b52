#pragma once
// The error bar of a damper result (docs/accuracy.md "The error bar"): a combined standard
// uncertainty u of the damping effect, made of what is known about that job,
//   u = sqrt(drift^2 + setting^2 + seed^2),
// - drift: how far D moved between the last two windows of steady_state_cycles cycles (the
//   truncation the job itself shows: a D still moving by that much per window); where two
//   such windows do not fit, between the excitation's two halves;
// - setting: the step and duration error the accuracy table (engine/accuracy_table.cpp)
//   measured for the finest setting this run is at least as fine as, less the reference's
//   seed scatter the table adds; a largest error is a bound, taken as the half width of a
//   rectangular distribution, so its standard uncertainty is bound / sqrt(3) (GUM 4.3.7);
// - seed: the seed-to-seed scatter the studies measured for its kind of bed (a result with
//   repeats of its own gets theirs in the store: results/store_sweep_columns.cpp).
// The plotted error bar is +-2u (coverage factor 2). A result whose D is still moving,
// whose settings no study measured, or whose 2u exceeds numerics.accuracy_dB says so in
// its warnings.
#include <vector>

#include "result.hpp"
#include "scene.hpp"

namespace granudamp {

// A seed-to-seed scatter the studies measured (sample standard deviation of the damping
// effect over packings that differ in nothing but the seed): the figure a result with no
// repeats of its own takes for its kind of bed.
struct MeasuredSeedScatter {
  PackingMethod packing;
  double diameter_m;
  double scatter_dB;
  const char* measured_on;  // the study sweep and its bed
};
const std::vector<MeasuredSeedScatter>& measured_seed_scatter();

// The terms of a result's uncertainty and their combination, for a damper scene run at
// `time_step_s` (the automatic step being `auto_time_step_s`) with excitation over
// `excitation_s`, given the levels (dB) of its end-aligned windows, oldest first.
struct UncertaintyInputs {
  double time_step_s = 0;
  double auto_time_step_s = 0;
  double excitation_s = 0;
  std::vector<double> window_levels_dB;
  double window_s = 0;              // the windows' length
  bool windows_are_halves = false;  // the two halves of the excitation, not whole windows
  double granules = 0;              // the bed's count (0: the planner's, planned_granules)
};
Uncertainty estimate_uncertainty(const DamperScene& scene, const UncertaintyInputs& in);

// u combined from its terms (absent terms count 0).
double combined_uncertainty_dB(std::optional<double> drift_dB, std::optional<double> setting_dB,
                               double seed_scatter_dB);

// The warnings a result carries for its uncertainty (appended to `warnings`).
void add_uncertainty_warnings(const DamperScene& scene, const DamperResult& r,
                              std::vector<std::string>& warnings);

}  // namespace granudamp
