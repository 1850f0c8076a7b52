#!/usr/bin/env bash
# Runs the accuracy study's sweeps (examples/studies/*.json) in order, one worker at
# nice 10, and after each one exports the whole study store to
# examples/studies/results/quick.jsonl.gz (docs/accuracy.md). Resumable: a sweep that is
# run again skips what is done, so stopping and starting this script loses at most the
# running job. Two of these may run at once on one store (each with its own sweeps): the
# store takes both, and each writes its export under its own temporary name first.
#   usage: scripts/run_study.sh [STORE] [SWEEP.json...]   (default: build/study.sqlite, all)
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
bin=${GRANUDAMP:-$top/build/app/granudamp}
db=${1:-$top/build/study.sqlite}
shift || true
sweeps=("$@")
[ ${#sweeps[@]} -gt 0 ] || sweeps=("$top"/examples/studies/*.json)
out=$top/examples/studies/results/quick.jsonl.gz
for sweep in "${sweeps[@]}"; do
  echo "== $(date -u +%H:%M:%S) $sweep" >&2
  nice -n 10 "$bin" sweep "$sweep" --db "$db" --workers 1 --threads-per-job 1 >/dev/null || \
    echo "   (some jobs failed; see granudamp results --db $db)" >&2
  part=${out%.jsonl.gz}.part$$.jsonl.gz
  "$bin" export --db "$db" --out "$part" && mv "$part" "$out"
done
echo "== $(date -u +%H:%M:%S) done" >&2
