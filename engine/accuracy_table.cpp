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
  // seed-to-seed scatter of the reference: 0.028 dB (added to every error)
  static const std::vector<MeasuredSetting> settings = {
      {"dt 1 x auto, 0.15 s, E x 0.01", 1, 0.15, 0.01, 0.482, "quick, quick_f170, quick_f290"},
      {"dt 1 x auto, 0.15 s, E x 0.1", 1, 0.15, 0.1, 0.269, "quick, quick_f170, quick_f290"},
      {"dt 1 x auto, 0.06 s", 1, 0.06, 1, 0.295, "quick"},
      {"dt 1 x auto, 0.1 s", 1, 0.1, 1, 0.226, "quick"},
      {"dt 1 x auto, 0.15 s", 1, 0.15, 1, 0.202, "quick, quick_f170, quick_f290"},
      {"dt 1 x auto, 0.2 s", 1, 0.2, 1, 0.061, "quick"},
      {"dt 1 x auto, 0.3 s", 1, 0.3, 1, 0.031, "quick"},
      {"dt 0.5 x auto, 0.15 s", 0.5, 0.15, 1, 0.122, "quick"},
      {"dt 0.45 x auto, 0.15 s", 0.45, 0.15, 1, 0.126, "quick"},
      {"dt 0.25 x auto, 0.15 s", 0.25, 0.15, 1, 0.136, "quick"},
  };
  return settings;
}

double reference_seed_scatter_dB() {
  return 0.028;  // docs/accuracy.md "Engine and scale": the reference's packings
}

}  // namespace granudamp
