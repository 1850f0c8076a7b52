# Sourced by the bench scripts (bench/*.sh); defines nothing but functions.

# The median of the numbers on standard input, one a line (the upper one of an even count).
median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }

# The --set arguments of a short job of a scene, into the array short_job: DURATION_S of
# excitation after at most SETTLE_MAX_S of settling, with the steady-state test on two
# cycles (the benches that time a job's start: jobs_in_parallel.sh, two_binaries.sh).
short_job_sets() {
  short_job=(--set numerics.duration_s="$1" --set numerics.settle_max_s="$2"
             --set numerics.steady_state_cycles=2)
}
