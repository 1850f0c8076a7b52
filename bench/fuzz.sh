#!/usr/bin/env bash
# Runs the libFuzzer targets of fuzz/ (docs/reliability.md "Fuzzing").
# usage: bench/fuzz.sh [--no-build] TARGET|all SECONDS [build-dir]
#        bench/fuzz.sh --build-only [build-dir]
#   TARGET: scene_reader sweep_reader optimisation_reader packing_reader override_parser
#           http_request
# Builds the targets with clang (AddressSanitizer, UndefinedBehaviorSanitizer) in the build
# dir (default build-fuzz/), seeds each corpus (build-fuzz/corpus/TARGET) from examples/
# and fuzz/seeds/, and runs each target for SECONDS on one core. Prints one line per target:
# executions, corpus size, findings. A finding (crash, sanitizer report, leak, timeout) is
# kept in build-fuzz/findings/TARGET/ and makes the script exit 1. --no-build runs what
# is built (the test suite builds once, then runs the targets side by side).
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
all=(scene_reader sweep_reader optimisation_reader packing_reader override_parser http_request)
build=yes
case "${1:-}" in
  --no-build) build=no; shift ;;
  --build-only) build=only; shift; set -- all 0 "$@" ;;
esac
[ $# -ge 2 ] || { sed -n '2,12p' "$0" >&2; exit 2; }
target=$1 seconds=$2 dir=${3:-$top/build-fuzz}
if [ "$target" = all ]; then targets=("${all[@]}"); else targets=("$target"); fi
for t in "${targets[@]}"; do
  [[ " ${all[*]} " == *" $t "* ]] || { echo "fuzz.sh: no target '$t' (accepted: ${all[*]} all)" >&2; exit 2; }
done
if [ $build != no ]; then
  command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ is missing (scripts/install-deps.sh)" >&2; exit 2; }
  cmake -S "$top" -B "$dir" -DCMAKE_CXX_COMPILER=clang++ -DGRANUDAMP_FUZZ=ON \
        -DCMAKE_BUILD_TYPE=Fuzz >/dev/null
  cmake --build "$dir" -j"$(nproc)" --target "${targets[@]/%/_fuzz}" >/dev/null
  [ $build != only ] || exit 0
fi

seed() {  # the examples the target reads, then the committed seeds
  case $1 in
    scene_reader) echo "$top"/examples/scenes/*.json ;;
    sweep_reader) echo "$top"/examples/sweeps/*.json ;;
    optimisation_reader) echo "$top"/examples/optimisations/*.json ;;
  esac
  [ -d "$top/fuzz/seeds/$1" ] && echo "$top/fuzz/seeds/$1"/*
  return 0
}

failed=0
for t in "${targets[@]}"; do
  corpus=$dir/corpus/$t findings=$dir/findings/$t
  mkdir -p "$corpus" "$findings"
  for f in $(seed "$t"); do cp "$f" "$corpus/"; done
  log=$dir/fuzz-$t.log
  # -rss_limit_mb: ASan's shadow counts; -timeout: one input taking longer is a finding.
  if ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
     "$dir/fuzz/${t}_fuzz" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 \
       -max_len=65536 -print_final_stats=1 -artifact_prefix="$findings/" "$corpus" >"$log" 2>&1; then
    result=ok
  else
    result="FINDING (see $log and $findings/)"
    failed=1
  fi
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  printf '%-20s %4s s  %9s executions  corpus %5s inputs  %s\n' "$t" "$seconds" "${execs:-?}" \
         "$(ls "$corpus" | wc -l)" "$result"
done
exit $failed
