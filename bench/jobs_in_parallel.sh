#!/usr/bin/env bash
# Which way does a sweep finish its jobs sooner on this machine: one job at a time on all
# the cores (`--workers 1 --threads-per-job N`), or N jobs at a time on one core each
# (`--workers N --threads-per-job 1`)? Runs the same short job both ways, the two ways
# alternating round by round, and prints the particle-steps per second of wall time each
# way gives the sweep in all (settling, set-up and process start included, as a sweep pays
# them), their medians and the median ratio:
#   round K: one job on N threads X particle-steps/s; N jobs on 1 thread each Y
#   median: one job on N threads X; N jobs on 1 thread each Y; ratio (N jobs / one job) R
# usage: bench/jobs_in_parallel.sh [rounds=3] [cores=$(nproc)] [scene=examples/scenes/paper-calibrated.json]
#        [duration_s=0.02] [settle_max_s=0.005]
# Needs a Release build (build/app/granudamp, or GRANUDAMP=...). Run it on an idle machine:
# anything else running takes cores from one way more than the other. It times a job's
# start, a bed settled for settle_max_s only (still falling, fewer contacts): on whole
# paper-scale jobs the gain measured 1.26x where this bench gave 1.65x (docs/performance.md
# "One job on both cores, or two jobs on one core each").
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
. "$top/bench/common.sh"
bin=${GRANUDAMP:-$top/build/app/granudamp}
rounds=${1:-3} cores=${2:-$(nproc)} scene=${3:-$top/examples/scenes/paper-calibrated.json}
short_job_sets "${4:-0.02}" "${5:-0.005}"
[ -x "$bin" ] || { echo "build first: cmake --build build --target granudamp" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

now_s() { date +%s.%N; }
# Particle-steps of a finished run (granules x steps, settling included) from its result.
particle_steps() {
  python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); print(r["granule_count"] * r["steps"])' "$1/result.json"
}
# Runs `count` copies of the job at once, each on `threads` threads; prints the
# particle-steps per second of wall time they gave together.
run_copies() {
  local count=$1 threads=$2 start end total=0 k pids=()
  start=$(now_s)
  for ((k = 0; k < count; ++k)); do
    "$bin" run "$scene" --threads "$threads" --out "$work/run$k" "${short_job[@]}" \
      >/dev/null 2>"$work/run$k.log" &
    pids+=($!)
  done
  for ((k = 0; k < count; ++k)); do
    wait "${pids[k]}" || { cat "$work/run$k.log" >&2; exit 1; }
  done
  end=$(now_s)
  for ((k = 0; k < count; ++k)); do total=$((total + $(particle_steps "$work/run$k"))); done
  awk -v n="$total" -v a="$start" -v b="$end" 'BEGIN {printf "%.3e\n", n / (b - a)}'
}

one=() many=()
for ((r = 1; r <= rounds; ++r)); do
  one+=("$(run_copies 1 "$cores")")
  many+=("$(run_copies "$cores" 1)")
  echo "round $r: one job on $cores threads ${one[-1]} particle-steps/s; $cores jobs on 1 thread each ${many[-1]}"
done
# The ratio of each round's pair, then their median: the two runs of a round saw the same
# machine most nearly.
ratios=()
for ((r = 0; r < rounds; ++r)); do
  ratios+=("$(awk -v m="${many[r]}" -v o="${one[r]}" 'BEGIN {printf "%.3f\n", m / o}')")
done
echo "median: one job on $cores threads $(printf '%s\n' "${one[@]}" | median);" \
  "$cores jobs on 1 thread each $(printf '%s\n' "${many[@]}" | median);" \
  "ratio ($cores jobs / one job) $(printf '%s\n' "${ratios[@]}" | median)"
