#!/usr/bin/env bash
# Runs LAMMPS (bench/lammps/run.sh) and granudamp side by side on the same
# reference scene, on the same cores, and prints one line per code and their ratio:
#   granudamp threads=2 particles=N steps=N particle_steps_per_s=X
#   lammps ranks=2 atoms=N steps=N loop_s=T particle_steps_per_s=X
#   ratio granudamp/lammps=R
# granudamp starts from the bed LAMMPS settled (its restart, dumped as x y z radius), so
# both codes time exactly the same packing. Each code runs `repeats` times; the medians
# are printed. granudamp runs with no binding set (its own thread placement, what
# `granudamp run` gives a user); LAMMPS with what its run.sh sets.
# usage: bench/peer.sh [cores=2] [steps=10000] [repeats=3] [workdir=${TMPDIR:-/tmp}/lammps-bench]
# Needs: apt-get install -y lammps openmpi-bin, and a Release build in build/.
set -euo pipefail
cores=${1:-2}; steps=${2:-10000}; repeats=${3:-3}; work=${4:-${TMPDIR:-/tmp}/lammps-bench}
here=$(cd "$(dirname "$0")" && pwd); top=$(cd "$here/.." && pwd)
. "$here/common.sh"
lammps_dir=${GRANUDAMP_LAMMPS_BENCH:-$top/bench/lammps}
bench=${GRANUDAMP_BENCH_BINARY:-$top/build/bench/reference_bench}
[ -x "$bench" ] || { echo "build first: cmake --build build --target reference_bench" >&2; exit 2; }

lammps_lines=()
for ((k = 0; k < repeats; ++k)); do
  lammps_lines+=("$(bash "$lammps_dir/run.sh" "$cores" 150000 "$steps" "$work")")
  echo "# lammps run $((k + 1)): ${lammps_lines[-1]}" >&2
done
if [ ! -f "$work/settled.dump" ] || [ "$work/settled.restart" -nt "$work/settled.dump" ]; then
  printf 'units si\natom_style sphere\natom_modify map array\nboundary f f f\nread_restart settled.restart\nwrite_dump all custom settled.dump id x y z radius modify sort id\n' > "$work/dump.in"
  (cd "$work" && lmp -in dump.in -log none >/dev/null)
fi
g_line=$("$bench" --packing "$work/settled.dump" --steps "$steps" --threads "$cores" --repeats "$repeats")
l_rate=$(printf '%s\n' "${lammps_lines[@]}" | sed -n 's/.*particle_steps_per_s=\([^ ]*\).*/\1/p' | median)
l_line=$(printf '%s\n' "${lammps_lines[@]}" | grep -F "particle_steps_per_s=$l_rate" | head -n 1)
g_rate=$(printf '%s\n' "$g_line" | sed -n 's/.*particle_steps_per_s=\([^ ]*\).*/\1/p')
echo "$g_line"
echo "$l_line"
awk -v g="$g_rate" -v l="$l_rate" 'BEGIN {printf "ratio granudamp/lammps=%.3f\n", g / l}'
