#include "accuracy_plan.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "error.hpp"
#include "packing.hpp"
#include "run_setup.hpp"
#include "simulate.hpp"

namespace granudamp {
namespace {

// Whether granules_of is a bound, not the count: a fill ratio of a bed that is not poured
// before it runs.
bool granules_bounded(const DamperScene& s) {
  return s.granules.packing_file.empty() && packing_capacity_is_bound(s.granules.packing) &&
         s.granules.fill_ratio.has_value();
}

// Settle (at most settle_max_s) and excitation, both at the plan's step.
void add_cost(const DamperScene& scene, AccuracyPlan& p) {
  p.steps = p.granules > 0 ? (scene.numerics.settle_max_s + p.duration_s) / p.time_step_s : 0;
  p.predicted_cpu_s = predicted_cpu_s(p.granules, p.steps);
}

}  // namespace

double planned_granules(const DamperScene& s) {
  if (!s.granules.packing_file.empty()) {
    return static_cast<double>(read_packing_file(s.granules.packing_file, s.link).size());
  }
  return requested_granule_count(s);
}

const StudyBedFamily& study_bed_of(double granules) {
  const std::vector<StudyBedFamily>& beds = study_beds();
  const double g = std::max(granules, 1.0);
  const StudyBedFamily* nearest = &beds.front();
  double best = std::numeric_limits<double>::infinity();
  for (const StudyBedFamily& b : beds) {
    // log distance from the count to the family's range (0 inside it)
    const double d = g < b.fewest_granules ? std::log(b.fewest_granules / g)
                     : g > b.most_granules ? std::log(g / b.most_granules)
                                           : 0.0;
    if (d < best) {
      best = d;
      nearest = &b;
    }
  }
  return *nearest;
}

double predicted_cpu_s(double granules, double steps) {
  if (!(granules > 0)) return 0;  // no granules: the closed form, no DEM
  const CostModel& m = cost_model();
  return steps * (m.seconds_per_step + granules / m.particle_steps_per_s);
}

AccuracyPlan cost_as_given(const DamperScene& scene) {
  AccuracyPlan p;
  p.setting = "as given";
  p.planned = false;
  p.time_step_s = scene.numerics.time_step_s.value_or(time_step_bounds(scene).auto_time_step_s);
  p.duration_s = scene.numerics.duration_s;
  p.youngs_modulus_Pa = scene.granules.material.youngs_modulus_Pa;
  p.granules = planned_granules(scene);
  p.granules_upper_bound = granules_bounded(scene);
  add_cost(scene, p);
  return p;
}

std::vector<AccuracyPlan> plan_candidates(const DamperScene& scene, double target_dB,
                                          bool allow_bed_changes) {
  std::vector<AccuracyPlan> plans;
  const double granules = planned_granules(scene);
  const StudyBed bed = study_bed_of(granules).bed;
  for (const MeasuredSetting& m : measured_settings()) {
    if (m.bed != bed) continue;
    const bool changes_bed = m.youngs_modulus_factor != 1.0;
    if (changes_bed && !allow_bed_changes) continue;
    DamperScene s = scene;
    s.granules.material.youngs_modulus_Pa *= m.youngs_modulus_factor;
    s.numerics.time_step_s.reset();
    AccuracyPlan p;
    p.setting = std::string(m.name) + " (measured on " + m.measured_on + ")";
    p.target_dB = target_dB;
    p.promised_error_dB = m.error_dB;
    p.time_step_s = m.time_step_fraction_of_auto * time_step_bounds(s).auto_time_step_s;
    p.duration_s = m.duration_s;
    p.youngs_modulus_Pa = s.granules.material.youngs_modulus_Pa;
    p.changes_bed = changes_bed;
    p.granules = granules;
    p.granules_upper_bound = granules_bounded(scene);
    add_cost(scene, p);
    plans.push_back(p);
  }
  return plans;
}

std::optional<AccuracyPlan> choose_plan(const DamperScene& scene, double target_dB,
                                        bool allow_bed_changes) {
  std::optional<AccuracyPlan> best;
  for (const AccuracyPlan& p : plan_candidates(scene, target_dB, allow_bed_changes)) {
    if (p.promised_error_dB > target_dB) continue;
    if (!best || p.predicted_cpu_s < best->predicted_cpu_s) best = p;
  }
  return best;
}

std::optional<AccuracyPlan> apply_accuracy_plan(DamperScene& scene) {
  if (!scene.numerics.accuracy_dB) return std::nullopt;
  const double target = *scene.numerics.accuracy_dB;
  const std::optional<AccuracyPlan> plan = choose_plan(scene, target);
  if (!plan) {
    double finest = 0;
    for (const AccuracyPlan& p : plan_candidates(scene, target)) {
      finest = finest == 0 ? p.promised_error_dB : std::min(finest, p.promised_error_dB);
    }
    const StudyBedFamily& bed = study_bed_of(planned_granules(scene));
    throw Error(ErrorKind::refused, "/numerics/accuracy_dB",
                number_text(target) +
                    " dB is finer than any setting the accuracy study measured on beds like "
                    "this one (the " +
                    bed.name + " beds, " + number_text(bed.fewest_granules) + " to " +
                    number_text(bed.most_granules) + " granules; docs/accuracy.md)",
                "a target of at least " + number_text(finest) + " dB");
  }
  scene.numerics.time_step_s = plan->time_step_s;
  scene.numerics.duration_s = plan->duration_s;
  return plan;
}

}  // namespace granudamp
