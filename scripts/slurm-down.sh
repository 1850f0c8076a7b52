#!/usr/bin/env bash
# Stops the cluster scripts/slurm-up.sh DIR started (its slurmd, slurmctld and munged, by
# their pid files), waiting until each has gone. usage: scripts/slurm-down.sh DIR
set -uo pipefail
dir=$1
stop() {
  local pid_file=$1
  [ -f "$pid_file" ] || return 0
  local pid; pid=$(cat "$pid_file")
  if [ -n "$pid" ] && kill "$pid" 2>/dev/null; then
    for _ in $(seq 1 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null || true
  fi
  rm -f "$pid_file"
}
stop "$dir/slurmd.pid"
stop "$dir/slurmctld.pid"
stop "$dir/munge/munged.pid"
exit 0
