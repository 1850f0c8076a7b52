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
      // The paper scene's beds (StudyBed::paper), from
      //   scripts/duration_from_series.py examples/studies/paper/results/paper.jsonl.gz
      //   --duration-summary 0.49 --time-step 2e-7 --durations 0.2,0.25,0.3,0.35,0.4,0.45
      //   --plan-rows paper 0.010 0.9
      // error_dB: the largest |damping effect at T - the run's own 0.5 s answer| plus the
      // paper beds' noise floor. The 0.5 s answer is the reference, so 0.5 s itself has no
      // row: those beds still creep at 0.5 s, by an amount not measured.
      {"dt 0.9 x auto, 0.2 s", 0.9, 0.2, 1, 0.543, "paper", StudyBed::paper},
      {"dt 0.9 x auto, 0.25 s", 0.9, 0.25, 1, 0.472, "paper", StudyBed::paper},
      {"dt 0.9 x auto, 0.3 s", 0.9, 0.3, 1, 0.387, "paper", StudyBed::paper},
      {"dt 0.9 x auto, 0.35 s", 0.9, 0.35, 1, 0.248, "paper", StudyBed::paper},
      {"dt 0.9 x auto, 0.4 s", 0.9, 0.4, 1, 0.151, "paper", StudyBed::paper},
      {"dt 0.9 x auto, 0.45 s", 0.9, 0.45, 1, 0.121, "paper", StudyBed::paper},
  };
  return settings;
}

const std::vector<StudyBedFamily>& study_beds() {
  // The granule counts of the runs each family's rows were measured on: the quick study's
  // 0.75 kg of 6 mm lead (every reference and knob run of the --plan-table rows) and the
  // paper study's coupled runs at 2e-7 s, 0.75 kg to the 0.4 m link's full bed of 3 mm lead.
  static const std::vector<StudyBedFamily> beds = {
      {StudyBed::quick, "quick", 582, 582, reference_seed_scatter_dB()},
      {StudyBed::paper, "paper", 4654, 22413, 0.01},
  };
  return beds;
}

double reference_seed_scatter_dB() {
  return 0.028;  // docs/accuracy.md "Engine and scale": the reference's packings
}

}  // namespace granudamp
