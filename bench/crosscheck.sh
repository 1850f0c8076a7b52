#!/usr/bin/env bash
# Cross-code check: LAMMPS and granudamp shake the same settled bed with the same
# constants, and print the bed's apparent mass (fraction of the bed's mass), its phase
# and the dissipated power per kg for both codes, with their ratio, at two drive
# amplitudes and with friction on and off (docs/contact-laws.md "Cross-code check").
#
#   case amplitude_m=A friction=MU
#   lammps    apparent_mass_ratio=.. phase_deg=.. power_W_per_kg=..
#   granudamp apparent_mass_ratio=.. phase_deg=.. power_W_per_kg=.. granules=N
#   ratio granudamp/lammps mass=.. phase=.. power=..
#
# The bed: lead spheres, d = 3 mm, fcc-placed in the 40 mm tube of the given length and
# settled by LAMMPS (bench/crosscheck/settle.in, once per length); granudamp starts from
# its dump. The tube, end caps included, follows z2 = A sin(2 pi 230 t).
# Constants matched (the script derives them; see the doc for why):
#  - Tsuji alpha: LAMMPS turns e = 0.04 into alpha by its polynomial; granudamp is given
#    that alpha (damping_alpha) and allows tension, as LAMMPS does;
#  - tangential damping: granudamp's c_t = alpha sqrt(m* k_t) = c_n sqrt(8 G*/((4/3) E*)),
#    so LAMMPS's x_gammat is that ratio for each pair;
#  - the wall: LAMMPS's wall/gran takes one E, nu for the contact and forms
#    E* = E/(2(1 - nu)) and G* = E/(4(2 - nu)(1 + nu)); the script picks the E, nu for
#    which these are the true lead-steel E*, G* that granudamp uses.
# usage: bench/crosscheck.sh [length_m=0.06] [cycles=10] [ranks=2] [workdir]
#   (settling steps: GRANUDAMP_CROSSCHECK_SETTLE_STEPS, default 150000 = 0.15 s)
# Needs: apt-get install -y lammps openmpi-bin, and a Release build in build/.
set -euo pipefail
length=${1:-0.06}; cycles=${2:-10}; ranks=${3:-2}
work=${4:-${TMPDIR:-/tmp}/granudamp-crosscheck-$length}
here=$(cd "$(dirname "$0")" && pwd); top=$(cd "$here/.." && pwd)
bin=${GRANUDAMP_CROSSCHECK_BINARY:-$top/build/bench/crosscheck}
[ -x "$bin" ] || { echo "build first: cmake --build build --target crosscheck" >&2; exit 2; }
command -v lmp >/dev/null || { echo "lmp not found: apt-get install -y lammps openmpi-bin" >&2; exit 2; }
launch=(lmp); [ "$ranks" -gt 1 ] && launch=(mpirun --allow-run-as-root --oversubscribe -np "$ranks" lmp)
window=$((cycles / 2)); every=10
nrun=$(awk -v c="$cycles" 'BEGIN {printf "%d", c / 230 / 1e-6 + 0.5}')

# Derived constants (lead granules E = 14 GPa, nu = 0.39; steel wall E = 206 GPa, nu = 0.3).
read -r alpha xgt_pair xgt_wall wall_E wall_nu < <(awk 'BEGIN {
  e = 0.04; Eg = 14e9; ng = 0.39; Ew = 206e9; nw = 0.3
  alpha = 1.2728 - 4.2783*e + 11.087*e^2 - 22.348*e^3 + 27.467*e^4 - 18.022*e^5 + 4.8218*e^6
  Ep = 1 / (2 * (1 - ng^2) / Eg); Gp = 1 / (2 * 2 * (2 - ng) * (1 + ng) / Eg)
  Es = 1 / ((1 - ng^2) / Eg + (1 - nw^2) / Ew); Gs = 1 / (2 * (2 - ng) * (1 + ng) / Eg + 2 * (2 - nw) * (1 + nw) / Ew)
  # LAMMPS wall: G*/E* = (1 - nu) / (2 (2 - nu)(1 + nu)), decreasing in nu: bisect.
  lo = 0; hi = 0.5
  for (k = 0; k < 60; ++k) { m = (lo + hi) / 2; if ((1 - m) / (2 * (2 - m) * (1 + m)) > Gs / Es) lo = m; else hi = m }
  nu = (lo + hi) / 2
  printf "%.6g %.6g %.6g %.6g %.6g\n", alpha, sqrt(8 * Gp / (4 / 3 * Ep)), sqrt(8 * Gs / (4 / 3 * Es)), Es * 2 * (1 - nu), nu }')
echo "# alpha=$alpha x_gammat pair=$xgt_pair wall=$xgt_wall lammps wall E=$wall_E nu=$wall_nu (length $length m, $cycles cycles, last $window measured)" >&2

mkdir -p "$work"
vars=(-var length "$length" -var xgt_pair "$xgt_pair" -var xgt_wall "$xgt_wall" -var wall_E "$wall_E" -var wall_nu "$wall_nu")
if [ ! -f "$work/settled.dump" ]; then
  echo "# settling the bed in LAMMPS" >&2
  (cd "$work" && "${launch[@]}" -in "$here/crosscheck/settle.in" "${vars[@]}" -var mu 0.3 -var nsettle "${GRANUDAMP_CROSSCHECK_SETTLE_STEPS:-150000}" -log settle.log >/dev/null)
fi

# Least-squares fit of the momentum P(t) ~ C + a cos wt + b sin wt over the last window;
# the tube's force on the bed is F = i w P, its acceleration -w^2 Z2 with Z2 = -i A.
lammps_figures() {
  awk -v A="$1" -v tw="$((cycles - window))" -v T="$((cycles))" 'BEGIN {w = 2 * 3.141592653589793 * 230}
    { t = $1; if (t < tw / 230) next; c = cos(w*t); s = sin(w*t)
      n++; Sc += c; Ss += s; Scc += c*c; Sss += s*s; Scs += c*s; Sy += $2; Syc += $2*c; Sys += $2*s }
    END {
      # Solve the 3x3 normal equations [n Sc Ss; Sc Scc Scs; Ss Scs Sss] [C a b] = [Sy Syc Sys].
      m11=n; m12=Sc; m13=Ss; m22=Scc; m23=Scs; m33=Sss
      det = m11*(m22*m33-m23*m23) - m12*(m12*m33-m23*m13) + m13*(m12*m23-m22*m13)
      a = (m11*(Syc*m33-m23*Sys) - Sy*(m12*m33-m23*m13) + m13*(m12*Sys-Syc*m13)) / det
      b = (m11*(m22*Sys-Syc*m23) - m12*(m12*Sys-Syc*m13) + Sy*(m12*m23-m22*m13)) / det
      # P = Re((a - i b) e^{iwt}); F = i w (a - i b) = w b + i w a; accel = -w^2 (-i A) = i w^2 A.
      Fr = w * b; Fi = w * a; Mr = Fi / (w * w * A); Mi = -Fr / (w * w * A)
      print Mr, Mi, 0.5 * (Fr * w * A) }' "$2"
}

for amplitude in 4.69e-6 9.38e-6; do
  for mu in 0.3 0; do
    echo "case amplitude_m=$amplitude friction=$mu"
    # LAMMPS's answer does not change with granudamp: kept per case in the work folder.
    momentum="$work/momentum-$amplitude-$mu-$cycles.txt"
    if [ ! -s "$momentum" ]; then
      (cd "$work" && "${launch[@]}" -in "$here/crosscheck/shake.in" "${vars[@]}" -var mu "$mu" \
        -var amplitude "$amplitude" -var nrun "$nrun" -var every "$every" -log shake.log >/dev/null)
      mv "$work/momentum.txt" "$momentum"
    fi
    bed_kg=$(awk 'NR == 4 {print $1 * 11400 * 4 / 3 * 3.141592653589793 * 0.0015^3}' "$work/settled.dump")
    read -r mr mi power < <(lammps_figures "$amplitude" "$momentum")
    l_line=$(awk -v mr="$mr" -v mi="$mi" -v p="$power" -v kg="$bed_kg" 'BEGIN {
      printf "lammps    apparent_mass_ratio=%.4f phase_deg=%.2f power_W_per_kg=%.4g", sqrt(mr*mr+mi*mi)/kg, atan2(mi, mr)*180/3.141592653589793, p/kg}')
    g_line=$(OMP_NUM_THREADS=$ranks "$bin" --packing "$work/settled.dump" --length "$length" --amplitude "$amplitude" \
      --friction "$mu" --alpha "$alpha" --cycles "$cycles" --window "$window" --threads "$ranks")
    echo "$l_line"
    echo "$g_line"
    value() { printf '%s\n' "$1" | sed -n "s/.*$2=\([^ ]*\).*/\1/p"; }
    awk -v gm="$(value "$g_line" apparent_mass_ratio)" -v lm="$(value "$l_line" apparent_mass_ratio)" \
        -v gp="$(value "$g_line" phase_deg)" -v lp="$(value "$l_line" phase_deg)" \
        -v gw="$(value "$g_line" power_W_per_kg)" -v lw="$(value "$l_line" power_W_per_kg)" \
        'BEGIN {printf "ratio granudamp/lammps mass=%.3f phase=%.3f power=%.3f\n", gm/lm, gp/lp, gw/lw}'
  done
done
