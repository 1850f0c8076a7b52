// granudamp's half of bench/crosscheck.sh: a settled bed (LAMMPS dump 'id x y z radius')
// in the 40 mm tube of the given length, the tube (end caps included) prescribed to
// z2 = A sin(w t) at 230 Hz, with the constants LAMMPS is given (Tsuji alpha as LAMMPS
// computes it, tension allowed, dt = 1e-6 s). Prints one line:
//   granudamp apparent_mass_ratio=M/M_bed phase_deg=P power_W_per_kg=W granules=N
// measured over the last --window cycles of --cycles.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>

#include "engine/simulate.hpp"

using namespace granudamp;

int main(int argc, char** argv) {
  CLI::App app{"granudamp on the cross-check bed (bench/crosscheck.sh)"};
  std::string packing;
  double length_m = 0.3, amplitude_m = 4.69e-6, friction = 0.3, alpha = 1.118;
  int cycles = 10, window = 5, threads = 2;
  app.add_option("--packing", packing, "settled bed: LAMMPS dump 'id x y z radius'")->required();
  app.add_option("--length", length_m, "tube length, m");
  app.add_option("--amplitude", amplitude_m, "drive amplitude, m");
  app.add_option("--friction", friction, "Coulomb friction, granule-granule and granule-wall");
  app.add_option("--alpha", alpha, "Tsuji damping constant (LAMMPS's value for e)");
  app.add_option("--cycles", cycles, "drive cycles simulated");
  app.add_option("--window", window, "last cycles measured");
  app.add_option("--threads", threads, "OpenMP threads");
  CLI11_PARSE(app, argc, argv);

  DamperScene s;
  s.link.model = LinkModel::prescribed;
  s.link.length_m = length_m;
  s.link.inner_diameter_m = 0.04;
  s.excitation.frequency_Hz = 230;
  s.excitation.amplitude_m = amplitude_m;
  s.granules.packing_file = packing;
  s.granules.diameter_m = 3e-3;
  s.granules.material.youngs_modulus_Pa = 14e9;
  s.granules.material.poisson_ratio = 0.39;
  s.granules.material.density_kg_m3 = 11400;
  s.granules.material.restitution.reset();
  s.granules.material.damping_alpha = alpha;
  s.granules.material.friction = friction;
  s.granules.friction_wall = friction;
  s.wall.youngs_modulus_Pa = 206e9;
  s.wall.poisson_ratio = 0.3;
  s.effects.friction = friction > 0;
  s.contact.normal_tension = NormalTension::allow;
  s.numerics.time_step_s = 1e-6;
  s.numerics.duration_s = cycles / 230.0;
  s.numerics.steady_state_cycles = window;
  s.numerics.skin_fraction = 0.1;
  RunOptions o;
  o.threads = threads;
  const DamperResult r = run_damper(s, o);
  std::printf("granudamp apparent_mass_ratio=%.4f phase_deg=%.2f power_W_per_kg=%.4g granules=%d\n",
              *r.apparent_mass_kg / r.granule_mass_kg, *r.apparent_mass_phase_deg,
              *r.dissipated_power_W / r.granule_mass_kg, r.granule_count);
  return 0;
}
