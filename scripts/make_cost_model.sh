#!/usr/bin/env bash
# Measures the accuracy planner's cost model on this machine (bench/cost_model_bench: CPU
# seconds of one thread on the quick scene at three granule counts) and writes the fit,
# with where and when it was measured, into engine/cost_model.cpp (docs/accuracy.md "Cost
# model"). `granudamp plan` prints that origin beside every prediction.
#   usage: scripts/make_cost_model.sh [BUILD_DIR [BENCH_OUTPUT]]
# (default: build; builds and runs the bench). With BENCH_OUTPUT, the saved output of a
# bench run on this machine is fitted instead (its first line: "# load average L").
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
cpu=$(grep -m1 'model name' /proc/cpuinfo | sed 's/.*: //; s/  */ /g')
if [ $# -ge 2 ]; then
  out=$(cat "$2")
else
  cmake --build "$build" --target cost_model_bench -j2 >/dev/null
  out="# load average $(cut -d' ' -f1 /proc/loadavg)
$(nice -n 10 "$build"/bench/cost_model_bench)"
fi
echo "$out"
load=$(echo "$out" | sed -n 's/^# load average //p')
fit=$(echo "$out" | grep '^cost_model ')
rate=$(echo "$fit" | sed 's/.*particle_steps_per_s=\([^ ]*\).*/\1/')
per_step=$(echo "$fit" | sed 's/.*seconds_per_step=\([^ ]*\).*/\1/')
runs=$(echo "$fit" | sed 's/.*runs=\([^ ]*\).*/\1/')
counts=$(echo "$out" | grep '^granules=' | sed 's/granules=\([0-9]*\).*/\1/' | paste -sd/)
origin="bench/cost_model_bench, CPU time of one thread, quick scene at $counts granules ($runs runs), $(date -u +%Y-%m-%d) on $cpu (load average $load)"
cat > engine/cost_model.cpp <<CPP
// The accuracy planner's cost model (docs/accuracy.md "Cost model"), measured by
// scripts/make_cost_model.sh; do not edit by hand: run it again on the machine whose
// CPU time the planner should predict.
#include "accuracy_plan.hpp"

namespace granudamp {

const CostModel& cost_model() {
  static const CostModel model{${rate}, ${per_step},
                               "${origin}"};
  return model;
}

}  // namespace granudamp
CPP
clang-format -i engine/cost_model.cpp
