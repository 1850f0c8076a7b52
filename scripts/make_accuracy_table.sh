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
  };
  return settings;
}

double reference_seed_scatter_dB() {
  return ${scatter_dB};  // docs/accuracy.md "Engine and scale": the reference's packings
}

}  // namespace granudamp
CPP
clang-format -i engine/accuracy_table.cpp
