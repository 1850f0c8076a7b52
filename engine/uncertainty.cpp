#include "uncertainty.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "accuracy_plan.hpp"
#include "error.hpp"

namespace granudamp {
namespace {

// Relative slack on comparing a run's settings with a table row's: the row's time step was
// written to four figures (4.394e-7 s), so a run at "1 x auto" differs from it by ~1e-4.
constexpr double kSettingSlack = 1e-3;

struct SettingTerm {
  std::optional<double> standard_dB;
  std::string name;
};

// The finest-promising row of the table measured on the scene's study bed (study_bed_of)
// that the run is at least as fine as: a step no larger than the row's fraction of the
// automatic one, an excitation no shorter than its duration, the bed as given. Its error
// less that bed's noise floor is what the step and the duration cost; as a largest error
// it is a bound, so its standard uncertainty is bound / sqrt(3).
SettingTerm setting_term(const DamperScene& scene, const UncertaintyInputs& in) {
  SettingTerm term;
  if (!(in.auto_time_step_s > 0)) return term;
  const double fraction = in.time_step_s / in.auto_time_step_s;
  const StudyBedFamily& bed = study_bed_of(in.granules > 0 ? in.granules : planned_granules(scene));
  const double seed = bed.seed_scatter_dB;
  double best = std::numeric_limits<double>::infinity();
  for (const MeasuredSetting& m : measured_settings()) {
    if (m.youngs_modulus_factor != 1.0 || m.bed != bed.bed) continue;
    if (fraction > m.time_step_fraction_of_auto * (1 + kSettingSlack)) continue;
    if (in.excitation_s < m.duration_s * (1 - kSettingSlack)) continue;
    const double own = std::max(0.0, m.error_dB - seed);
    if (own < best) {
      best = own;
      term.name = std::string(m.name) + " (measured on " + m.measured_on + ")";
    }
  }
  if (std::isfinite(best)) term.standard_dB = best / std::sqrt(3.0);
  return term;
}

// The studies' figure for the scene's kind of bed: none for a bed the seed does not move (a
// lattice, a packing file); else the figure of the same packing method (any, if none) with
// the nearest granule diameter.
void seed_term(const DamperScene& s, Uncertainty& u) {
  if (!s.granules.packing_file.empty()) {
    u.seed_scatter_source = "none: the packing file fixes the bed, the seed does not move it";
    return;
  }
  if (s.granules.packing == PackingMethod::lattice) {
    u.seed_scatter_source = "none: a lattice bed does not depend on the seed";
    return;
  }
  const MeasuredSeedScatter* nearest = nullptr;
  const auto better = [&](const MeasuredSeedScatter& m) {
    if (nearest == nullptr) return true;
    const bool same = m.packing == s.granules.packing,
               nearest_same = nearest->packing == s.granules.packing;
    if (same != nearest_same) return same;
    return std::abs(m.diameter_m - s.granules.diameter_m) <
           std::abs(nearest->diameter_m - s.granules.diameter_m);
  };
  for (const MeasuredSeedScatter& m : measured_seed_scatter()) {
    if (better(m)) nearest = &m;
  }
  u.seed_scatter_dB = nearest->scatter_dB;
  u.seed_scatter_source = nearest->measured_on;
}

}  // namespace

const std::vector<MeasuredSeedScatter>& measured_seed_scatter() {
  // Each the sample standard deviation of damping_effect_dB over five seeds, the rest of
  // the scene equal (docs/accuracy.md "Engine and scale" and "Knobs on the paper scene").
  static const std::vector<MeasuredSeedScatter> figures = {
      {PackingMethod::random, 6e-3, reference_seed_scatter_dB(),
       "examples/studies/01-reference.json: quick scene, 0.75 kg of 6 mm lead poured at "
       "random, 5 seeds"},
      {PackingMethod::poured, 3e-3, 0.010,
       "examples/studies/paper/acc-reference-0p75kg-poured.json: paper scene, 0.75 kg of 3 mm "
       "lead poured, 5 seeds"},
  };
  return figures;
}

double combined_uncertainty_dB(std::optional<double> drift_dB, std::optional<double> setting_dB,
                               double seed_scatter_dB) {
  const double drift = drift_dB.value_or(0), setting = setting_dB.value_or(0);
  return std::sqrt(drift * drift + setting * setting + seed_scatter_dB * seed_scatter_dB);
}

Uncertainty estimate_uncertainty(const DamperScene& scene, const UncertaintyInputs& in) {
  Uncertainty u;
  const std::vector<double>& levels = in.window_levels_dB;
  if (levels.size() >= 2) u.drift_dB = std::abs(levels.back() - levels[levels.size() - 2]);
  u.drift_window_s = in.window_s;
  u.drift_over_halves = in.windows_are_halves;
  const SettingTerm setting = setting_term(scene, in);
  u.setting_dB = setting.standard_dB;
  u.setting = setting.name;
  seed_term(scene, u);
  u.damping_effect_dB = combined_uncertainty_dB(u.drift_dB, u.setting_dB, u.seed_scatter_dB);
  u.transmissibility_dB = u.damping_effect_dB;
  return u;
}

void add_uncertainty_warnings(const DamperScene& scene, const DamperResult& r,
                              std::vector<std::string>& warnings) {
  if (r.closed_form) return;
  if (!r.steady_state_reached) {
    warnings.push_back(
        "steady state not reached: the link amplitude of the last two windows of " +
        std::to_string(scene.numerics.steady_state_cycles) +
        " cycles differs by more than numerics.steady_state_tolerance (" +
        number_text(scene.numerics.steady_state_tolerance) +
        "), so the damping effect may still be moving; a longer numerics.duration_s settles it");
  }
  if (!r.uncertainty) return;
  const Uncertainty& u = *r.uncertainty;
  if (!u.drift_dB) {
    warnings.push_back(
        "the run holds too few samples to measure its drift, so its error bar lacks that term; "
        "a numerics.duration_s of at least two windows of numerics.steady_state_cycles cycles "
        "measures it");
  } else if (u.drift_over_halves) {
    warnings.push_back(
        "the run holds fewer than two windows of " +
        std::to_string(scene.numerics.steady_state_cycles) +
        " cycles, so its drift is measured between the two halves of its excitation (" +
        number_text(u.drift_window_s) +
        " s each), the first of which holds the start; a numerics.duration_s of at least two "
        "windows measures it as every other run's");
  }
  if (!u.setting_dB) {
    warnings.push_back(
        "this run's time step or excitation time is coarser than every setting the accuracy "
        "study measured (docs/accuracy.md \"The planner\"), so its error bar holds no step and "
        "duration term and is a lower bound");
  }
  if (scene.numerics.accuracy_dB && 2 * u.damping_effect_dB > *scene.numerics.accuracy_dB) {
    warnings.push_back("the error bar, +-" + number_text(2 * u.damping_effect_dB) +
                       " dB (2 x the uncertainty), is wider than numerics.accuracy_dB = " +
                       number_text(*scene.numerics.accuracy_dB) + " dB");
  }
}

}  // namespace granudamp
