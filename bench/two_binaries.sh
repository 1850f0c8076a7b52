#!/usr/bin/env bash
# Is a change to the engine faster? Runs the same short job with two granudamp binaries,
# alternating run by run so that both see the machine as alike as it can be, and prints
# each run's particle-steps per second (the engine's own figure in result.json: the whole
# run, settling included, process start not), each binary's median and the median of the
# rounds' ratios:
#   round K: A X particle-steps/s; B Y; ratio (B / A) R
#   median: A X; B Y; ratio (B / A) R
# usage: bench/two_binaries.sh BINARY_A BINARY_B [rounds=3] [threads=$(nproc)]
#        [scene=examples/scenes/paper-calibrated.json] [duration_s=0.02] [settle_max_s=0.005]
# THREADS_A / THREADS_B give one side its own thread count: the same binary twice with
# THREADS_A=1 THREADS_B=2 measures what a second thread gains, alternated with one thread
# so that a machine whose speed drifts from minute to minute drifts under both.
# Run it on an idle machine. Like bench/jobs_in_parallel.sh it times a job's start (a bed
# settled for settle_max_s only); a change whose effect grows with the contacts shows less.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
. "$top/bench/common.sh"
[ $# -ge 2 ] || { sed -n '2,15p' "$0" >&2; exit 2; }
a=$1 b=$2 rounds=${3:-3} threads=${4:-$(nproc)} scene=${5:-$top/examples/scenes/paper-calibrated.json}
threads_a=${THREADS_A:-$threads} threads_b=${THREADS_B:-$threads}
short_job_sets "${6:-0.02}" "${7:-0.005}"
for bin in "$a" "$b"; do
  [ -x "$bin" ] || { echo "two_binaries: $bin is not an executable" >&2; exit 2; }
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# Runs the job with binary $1 on $2 threads; prints its particle-steps per second.
rate() {
  "$1" run "$scene" --threads "$2" --out "$work/run" "${short_job[@]}" >/dev/null 2>"$work/run.log" ||
    { cat "$work/run.log" >&2; exit 1; }
  python3 -c 'import json,sys; print("%.4e" % json.load(open(sys.argv[1]))["particle_steps_per_s"])' \
    "$work/run/result.json"
}

ra=() rb=() ratios=()
for ((r = 1; r <= rounds; ++r)); do
  ra+=("$(rate "$a" "$threads_a")")
  rb+=("$(rate "$b" "$threads_b")")
  ratios+=("$(awk -v x="${ra[-1]}" -v y="${rb[-1]}" 'BEGIN {printf "%.3f\n", y / x}')")
  echo "round $r: A ${ra[-1]} particle-steps/s; B ${rb[-1]}; ratio (B / A) ${ratios[-1]}"
done
echo "median: A $(printf '%s\n' "${ra[@]}" | median); B $(printf '%s\n' "${rb[@]}" | median);" \
  "ratio (B / A) $(printf '%s\n' "${ratios[@]}" | median)"
