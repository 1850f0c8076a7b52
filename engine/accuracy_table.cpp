// The accuracy study's measured settings (docs/accuracy.md), the planner's table. Every
// figure here is measured: examples/studies/ holds the sweeps, the export in
// examples/studies/results/ their results, and
//   scripts/accuracy_study.py examples/studies/results/quick.jsonl.gz --plan-table
// prints these rows. A setting the study did not measure is not listed.
#include "accuracy_plan.hpp"

namespace granudamp {

const std::vector<MeasuredSetting>& measured_settings() {
  // {name, time step / automatic step, duration_s, Young's modulus factor, error_dB,
  // scenes}: error_dB is the largest |damping_effect_dB - the reference's| on the same
  // packing over the scenes named (quick: 230 Hz, quick_f170 / quick_f290: 170 / 290 Hz),
  // plus the reference's seed-to-seed scatter, since a user's packing is one of many.
  // seed-to-seed scatter of the reference: 0.026 dB (added to every error)
  static const std::vector<MeasuredSetting> settings = {
      {"dt 1 x auto, 0.15 s, E x 0.01", 1, 0.15, 0.01, 0.461, "quick, quick_f170, quick_f290"},
      {"dt 0.5 x auto, 0.3 s, E x 0.01", 0.5, 0.3, 0.01, 0.096, "quick"},
      {"dt 1 x auto, 0.15 s, E x 0.1", 1, 0.15, 0.1, 0.221, "quick, quick_f170, quick_f290"},
      {"dt 0.5 x auto, 0.3 s, E x 0.1", 0.5, 0.3, 0.1, 0.045, "quick"},
      {"dt 1 x auto, 0.1 s", 1, 0.1, 1, 0.204, "quick, quick_f170, quick_f290"},
      {"dt 1 x auto, 0.15 s", 1, 0.15, 1, 0.108, "quick, quick_f170, quick_f290"},
      {"dt 1 x auto, 0.3 s", 1, 0.3, 1, 0.052, "quick"},
      {"dt 0.5 x auto, 0.06 s", 0.5, 0.06, 1, 0.513, "quick"},
      {"dt 0.5 x auto, 0.1 s", 0.5, 0.1, 1, 0.122, "quick"},
      {"dt 0.5 x auto, 0.15 s", 0.5, 0.15, 1, 0.081, "quick"},
      {"dt 0.5 x auto, 0.3 s", 0.5, 0.3, 1, 0.026, "quick"},
      {"dt 0.25 x auto, 0.3 s", 0.25, 0.3, 1, 0.036, "quick"},
  };
  return settings;
}

double cost_model_particle_steps_per_s() {
  // cost model: median particle_steps_per_s of 27 DEM jobs = 1.567e+06, each on one thread of the
  // study's shared 2-core machine at nice 19
  return 1.567e+06;
}

}  // namespace granudamp
