#!/usr/bin/env bash
# Runs the paper-reproduction sweeps (examples/studies/paper/, docs/paper.md), printing each
# one's predicted cost (`granudamp plan`) before it runs, and after each sweep exports the
# study store to examples/studies/paper/results/paper.jsonl.gz, so finished jobs can be
# committed and a later session resumes instead of starting over.
#   usage: scripts/paper_study.sh [--fresh] [--plan-only] FIGURE|all [STORE]
#     FIGURE   a file name of examples/studies/paper/ without .json (00-central,
#              fig11-frequency, ...), all (the figures, cheapest first, docs/paper.md), or
#              accuracy (the accuracy study on the paper scene, acc-*.json,
#              docs/accuracy.md "The paper scene")
#     STORE    the study store (default build/paper.sqlite); jobs already in it, or imported
#              from the committed export, are reused and cost nothing
#     --fresh  recompute from scratch: a new empty store (build/paper-fresh-<FIGURE>.sqlite),
#              nothing imported, nothing reused; the export is left untouched
#     --plan-only  print the predicted cost and stop
# THREADS (default: all cores) sets the threads of each job; WORKERS (default 1) how many
# jobs run at a time. WORKERS=2 THREADS=1 on two cores runs two jobs side by side
# (bench/jobs_in_parallel.sh measures which way finishes more on a machine).
# Without --fresh the export is rewritten each time a job finishes, not only at the end of a
# sweep: a sweep longer than a session (fig11-frequency is about ten hours) loses at most the
# job that was running when the session ended, once the export is committed.
# PAPER_STUDY_DIR (default examples/studies/paper) is where the sweep files and results/ are.
# Stop a study with Ctrl-C or `kill` (SIGINT, SIGTERM): the running job goes back to the
# queue, and the next start resumes it from the beginning (a job is not checkpointed).
# Started in the background of a script (`nohup ... &`), it ignores SIGINT, as bash makes
# every background job of a non-interactive shell do: stop it with SIGTERM there.
set -euo pipefail
top=$(cd "$(dirname "$0")/.." && pwd)
bin=${GRANUDAMP:-$top/build/app/granudamp}
fresh=0 plan_only=0
while [ $# -gt 0 ]; do
  case "$1" in
    --fresh) fresh=1; shift ;;
    --plan-only) plan_only=1; shift ;;
    *) break ;;
  esac
done
figure=${1:?usage: scripts/paper_study.sh [--fresh] [--plan-only] FIGURE|all [STORE]}
dir=${PAPER_STUDY_DIR:-$top/examples/studies/paper}
out=$dir/results/paper.jsonl.gz
mkdir -p "$dir/results"
if [ "$figure" = all ]; then
  # Cheapest first (docs/paper.md "What it costs"): what finishes early is committed early.
  names=(00-central fig10-time fig12-mass fig12-mass-poured fig13-excitation fig14-length
         fig16-mu1 fig15-mu2 fig11-frequency scatter)
elif [ "$figure" = accuracy ]; then
  # The references first (the figures' own jobs, reused), then the knobs, cheapest first.
  names=(acc-reference acc-reference-0p75kg acc-reference-1p45kg acc-reference-2p175kg
         acc-granule-size-1p45kg acc-youngs-modulus acc-packing-poured-2p175kg
         acc-granule-size-2p175kg acc-youngs-modulus-1p45kg acc-integrator-0p75kg
         acc-settle-0p75kg acc-time-step-0p75kg acc-reference-0p75kg-170Hz
         acc-reference-0p75kg-290Hz acc-combined-0p75kg-170Hz acc-combined-0p75kg-290Hz
         acc-reference-0p75kg-poured)
else
  [ -f "$dir/$figure.json" ] || { echo "paper_study.sh: no $dir/$figure.json" >&2; exit 2; }
  names=("$figure")
fi
sweeps=()
for name in "${names[@]}"; do
  sweeps+=("$dir/$name.json")
done
if [ $fresh = 1 ]; then
  db=${2:-$top/build/paper-fresh-$figure.sqlite}
  rm -f "$db" "$db-wal" "$db-shm"
else
  db=${2:-$top/build/paper.sqlite}
  # The committed results go into the store first, so that what is done is reused.
  [ -f "$out" ] && [ ! -f "$db" ] && "$bin" import --db "$db" "$out" >&2
fi
threads=${THREADS:-$(nproc)} workers=${WORKERS:-1}
# The whole store, written beside the export and renamed over it: a reader (or a commit)
# never sees half a file.
export_store() {
  "$bin" export --db "$db" --out "${out%.jsonl.gz}.part.jsonl.gz" >&2 &&
    mv "${out%.jsonl.gz}.part.jsonl.gz" "$out"
}
# Passes the sweep's progress lines ("granudamp: sweep NAME: K/N done, ...") on to stderr
# and exports the store whenever K grows: each finished job is in the export at once. K
# starts at 0, so a resumed sweep's reused jobs cost one export more at its first line (a
# job can also finish before the first line). The store is SQLite in WAL mode, so the
# export reads it while the sweep writes.
export_as_jobs_finish() {
  local line done_jobs last=0
  while IFS= read -r line; do
    printf '%s\n' "$line" >&2
    [[ $line =~ ^granudamp:\ sweep\ .*:\ ([0-9]+)/[0-9]+\ done, ]] || continue
    done_jobs=${BASH_REMATCH[1]}
    if [ "$done_jobs" -gt "$last" ]; then
      # A failed export (a full disk) must not end this loop: the sweep writing into the
      # pipe would die of SIGPIPE mid-job. It is said, and the next job's export retries.
      export_store || echo "   (the export failed; the store still holds every result)" >&2
      last=$done_jobs
    fi
  done
}
# SIGINT/SIGTERM to this script stop the sweep cleanly: the sweep is sent SIGINT, its running
# job goes back to the queue (the next start resumes it), and the export keeps every job
# finished before. The sweep and the reader of its progress are two background processes
# joined by a FIFO, not a pipeline, so that the script knows the sweep's pid, and so that
# this script dying (SIGKILL) does not end the sweep by SIGPIPE mid-job.
work=$(mktemp -d)
sweep_pid="" reader_pid=""
cleanup() { rm -rf "$work"; }
trap cleanup EXIT
stop_study() {
  trap - INT TERM
  echo "== $(date -u +%H:%M:%S) paper_study.sh: SIG$1; stopping the sweep (its running job goes back to the queue)" >&2
  if [ -n "$sweep_pid" ]; then
    kill -INT "$sweep_pid" 2>/dev/null || true
    wait "$sweep_pid" 2>/dev/null || true
  fi
  [ -z "$reader_pid" ] || wait "$reader_pid" 2>/dev/null || true
  exit $((128 + $(kill -l "$1")))
}
trap 'stop_study INT' INT
trap 'stop_study TERM' TERM
for sweep in "${sweeps[@]}"; do
  echo "== $(date -u +%H:%M:%S) $(basename "$sweep")" >&2
  "$bin" plan "$sweep" >&2
  [ $plan_only = 1 ] && continue
  # stderr (the progress) into the FIFO, stdout (the results table) dropped; --fresh leaves
  # the export alone, so its progress only passes through.
  fifo=$work/progress
  rm -f "$fifo" && mkfifo "$fifo"
  if [ $fresh = 1 ]; then cat <"$fifo" >&2 & else export_as_jobs_finish <"$fifo" & fi
  reader_pid=$!
  "$bin" sweep "$sweep" --db "$db" --workers "$workers" --threads-per-job "$threads" 2>"$fifo" >/dev/null &
  sweep_pid=$!
  # wait returns early when a trapped signal arrives; stop_study then ends the script.
  status=0
  wait "$sweep_pid" || status=$?
  sweep_pid=""
  wait "$reader_pid" || true
  reader_pid=""
  [ $status = 0 ] || echo "   (some jobs failed; see granudamp results --db $db)" >&2
  [ $fresh = 1 ] || export_store
done
[ $plan_only = 1 ] || echo "== $(date -u +%H:%M:%S) done; redraw with: scripts/paper_figures.py $out --doc docs/paper.md --svg-dir docs/paper" >&2
