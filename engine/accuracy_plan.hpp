#pragma once
// The accuracy planner (docs/accuracy.md "The planner"): a damper scene that sets
// numerics.accuracy_dB, a target error on its damping effect, gets the cheapest settings
// the accuracy study measured to meet it. The study's figures are the table in
// accuracy_plan.cpp; the cost model is a fit to the study's own timings.
#include <optional>
#include <string>
#include <vector>

#include "scene.hpp"

namespace granudamp {

// The beds the accuracy study measured its settings on (docs/accuracy.md "The planner"):
// the quick scene's bed of 6 mm lead and the paper scene's beds of 3 mm lead. How long a
// bed takes to reach its steady state depends on the bed (the paper's beds creep for the
// whole 0.5 s, the quick bed is within 0.03 dB by 0.3 s), so a setting's promise holds
// for beds like the one it was measured on, and each setting names its bed.
enum class StudyBed { quick, paper };
struct StudyBedFamily {
  StudyBed bed;
  const char* name;
  double fewest_granules, most_granules;  // the granule counts of the runs measured
  double seed_scatter_dB;                 // the noise floor every error of its rows includes
};
const std::vector<StudyBedFamily>& study_beds();
// The study bed a scene of `granules` granules is judged by: the one whose measured range
// holds the count, else the one nearer on a log scale (a bed of 1,000 granules is nearer
// the quick beds' 582 than the paper beds' 4,654 or more; the two meet at about 1,650).
const StudyBedFamily& study_bed_of(double granules);
// How many granules the scene will move, as the planner counts them: the packing
// generator's own count (for a poured bed filled by fill_ratio an upper bound, the
// lattice's; packing_capacity).
double planned_granules(const DamperScene& scene);

// One setting the study measured: the time step as a fraction of the automatic one, the
// excitation duration, and the granules' Young's modulus as a fraction of the scene's (a
// bed shortcut: it changes the bed, so a run never applies it; `granudamp plan
// --allow-bed-changes` lists what it would save).
struct MeasuredSetting {
  const char* name;
  double time_step_fraction_of_auto;
  double duration_s;
  double youngs_modulus_factor;  // 1: the bed as given
  // Largest |error| of damping_effect_dB against the study's reference over the scenes
  // and frequencies it was measured on (docs/accuracy.md), dB.
  double error_dB;
  const char* measured_on;         // which study scenes give error_dB
  StudyBed bed = StudyBed::quick;  // the beds it holds for (study_bed_of)
};

// The settings the planner chooses from, cheapest last is not assumed: it costs each.
const std::vector<MeasuredSetting>& measured_settings();

// The quick reference's seed-to-seed scatter that every quick MeasuredSetting::error_dB
// includes (a user's packing is one of many): the setting's own error is error_dB minus
// this (StudyBedFamily::seed_scatter_dB for the paper's rows).
double reference_seed_scatter_dB();

// CPU seconds of one core for a run: steps x (seconds_per_step + granules /
// particle_steps_per_s), fitted to CPU times measured by bench/cost_model_bench
// (docs/accuracy.md "Cost model"; engine/cost_model.cpp, written by
// scripts/make_cost_model.sh).
struct CostModel {
  double particle_steps_per_s;
  double seconds_per_step;
  const char* origin;  // the bench, the date and the machine that measured it
};
const CostModel& cost_model();
double predicted_cpu_s(double granules, double steps);

struct AccuracyPlan {
  std::string setting;   // MeasuredSetting::name, or "as given" (cost_as_given)
  bool planned = true;   // false: the scene's own settings, no promise
  double target_dB = 0;  // numerics.accuracy_dB
  double promised_error_dB = 0;
  double time_step_s = 0;
  double duration_s = 0;
  double youngs_modulus_Pa = 0;
  bool changes_bed = false;           // a bed shortcut was chosen
  double granules = 0;                // expected count (the cost model's)
  bool granules_upper_bound = false;  // a poured bed filled by fill_ratio: the lattice's
                                      // count, which the pour may not reach (packing_capacity)
  double steps = 0;                   // settle_max_s / dt + duration / dt: an upper bound
  double predicted_cpu_s = 0;
};

// What `scene` costs and promises under each setting measured on its study bed
// (study_bed_of), in the table's order, bed shortcuts included only if `allow_bed_changes`.
std::vector<AccuracyPlan> plan_candidates(const DamperScene& scene, double target_dB,
                                          bool allow_bed_changes = false);

// The cheapest candidate whose promised error is within the target; nullopt if none is.
std::optional<AccuracyPlan> choose_plan(const DamperScene& scene, double target_dB,
                                        bool allow_bed_changes = false);

// The cost of `scene` with its own time step (or the automatic one) and duration:
// planned = false, no promise.
AccuracyPlan cost_as_given(const DamperScene& scene);

// For a scene with numerics.accuracy_dB: the chosen plan's time step and duration written
// into the scene, and the plan returned (never a bed shortcut). Throws Error at
// /numerics/accuracy_dB when no measured setting meets the target. A scene without a
// target is left alone (nullopt). Applying twice changes nothing more: the choice depends
// on no field it sets.
std::optional<AccuracyPlan> apply_accuracy_plan(DamperScene& scene);

}  // namespace granudamp
