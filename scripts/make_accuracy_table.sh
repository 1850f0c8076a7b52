#!/usr/bin/env bash
# Regenerates engine/accuracy_table.cpp (the accuracy planner's table) from the committed
# study export examples/studies/results/quick.jsonl.gz (docs/accuracy.md). The cost model
# is not the study's: scripts/make_cost_model.sh measures it.
set -euo pipefail
cd "$(dirname "$0")/.."
out=$(python3 scripts/accuracy_study.py examples/studies/results/quick.jsonl.gz --plan-table)
rows=$(echo "$out" | grep '^      {')
scatter=$(echo "$out" | grep 'seed-to-seed' | sed 's|^// ||')
scatter_dB=$(echo "$scatter" | grep -o '[0-9.]* dB' | head -1 | cut -d' ' -f1)
# The paper scene's beds: the duration knob from the series of the paper study's coupled
# runs of 0.5 s at the paper's dt = 2e-7 s (0.9 x the automatic 2.217e-7 s of 3 mm lead),
# each error plus the paper beds' noise floor (docs/accuracy.md "Knobs on the paper scene").
paper_cmd="scripts/duration_from_series.py examples/studies/paper/results/paper.jsonl.gz --duration-summary 0.49 --time-step 2e-7 --durations 0.2,0.25,0.3,0.35,0.4,0.45 --plan-rows paper 0.010 0.9"
paper=$(python3 $paper_cmd)
paper_rows=$(echo "$paper" | grep '^      {')
read -r _ _ _ paper_fewest paper_most paper_floor _ <<< "$(echo "$paper" | grep '^// family')"
cat > engine/accuracy_table.cpp <<CPP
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
  // ${scatter}
  static const std::vector<MeasuredSetting> settings = {
${rows}
      // The paper scene's beds (StudyBed::paper), from
      //   ${paper_cmd}
      // error_dB: the largest |damping effect at T - the run's own 0.5 s answer| plus the
      // paper beds' noise floor. The 0.5 s answer is the reference, so 0.5 s itself has no
      // row: those beds still creep at 0.5 s, by an amount not measured.
${paper_rows}
  };
  return settings;
}

const std::vector<StudyBedFamily>& study_beds() {
  // The granule counts of the runs each family's rows were measured on: the quick study's
  // 0.75 kg of 6 mm lead (every reference and knob run of the --plan-table rows) and the
  // paper study's coupled runs at 2e-7 s, 0.75 kg to the 0.4 m link's full bed of 3 mm lead.
  static const std::vector<StudyBedFamily> beds = {
      {StudyBed::quick, "quick", 582, 582, reference_seed_scatter_dB()},
      {StudyBed::paper, "paper", ${paper_fewest}, ${paper_most}, ${paper_floor}},
  };
  return beds;
}

double reference_seed_scatter_dB() {
  return ${scatter_dB};  // docs/accuracy.md "Engine and scale": the reference's packings
}

}  // namespace granudamp
CPP
clang-format -i engine/accuracy_table.cpp
