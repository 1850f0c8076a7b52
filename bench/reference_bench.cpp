// Speed on the reference scene of bench/lammps/ (bench.in): the LAMMPS-settled
// bed of 14,919 lead spheres in the 40 mm x 300 mm tube, the tube driven axially at
// 230 Hz, 4.69 um, dt = 1e-6 s, Hertz + Mindlin + Tsuji (e = 0.04, tension allowed as in
// LAMMPS), mu = 0.3, skin 0.3 mm. Prints one line per configuration:
//   granudamp threads=T particles=N steps=S particle_steps_per_s=X
// and, with --effects, the same scene with friction (and rotation) switched off, as the
// median of --repeats runs, to show what a disabled law saves.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "engine/simulate.hpp"

using namespace granudamp;

namespace {

DamperScene reference_scene(const std::string& packing, long steps) {
  DamperScene s;
  s.link.model = LinkModel::prescribed;
  s.excitation.frequency_Hz = 230;
  s.excitation.amplitude_m = 4.69e-6;
  s.granules.packing_file = packing;
  s.granules.diameter_m = 3e-3;
  s.granules.material.youngs_modulus_Pa = 14e9;
  s.granules.material.poisson_ratio = 0.39;
  s.granules.material.density_kg_m3 = 11400;
  s.granules.material.restitution = 0.04;
  s.granules.material.friction = 0.3;
  s.granules.friction_wall = 0.3;
  s.wall.youngs_modulus_Pa = 206e9;
  s.wall.poisson_ratio = 0.3;
  s.contact.normal_tension = NormalTension::allow;
  s.numerics.time_step_s = 1e-6;
  s.numerics.duration_s = static_cast<double>(steps) * 1e-6;
  s.numerics.steady_state_cycles = 1;
  s.numerics.skin_fraction = 0.1;
  return s;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double measure(const DamperScene& s, int threads, int repeats, int& particles) {
  std::vector<double> rates;
  for (int k = 0; k < repeats; ++k) {
    RunOptions o;
    o.threads = threads;
    const DamperResult r = run_damper(s, o);
    rates.push_back(r.stats.particle_steps_per_s);
    std::fprintf(stderr, "# granudamp run %d: particle_steps_per_s=%.4g\n", k + 1,
                 r.stats.particle_steps_per_s);
    particles = r.granule_count;
  }
  return median(rates);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"granudamp speed on the LAMMPS reference scene"};
  std::string packing;
  long steps = 10000;
  int threads = 2, repeats = 3;
  bool effects = false;
  app.add_option("--packing", packing, "settled bed: LAMMPS dump 'id x y z radius'")->required();
  app.add_option("--steps", steps, "time steps per run");
  app.add_option("--threads", threads, "OpenMP threads");
  app.add_option("--repeats", repeats, "runs per configuration (the median is printed)");
  app.add_flag("--effects", effects, "also time friction off and rotation off");
  CLI11_PARSE(app, argc, argv);

  DamperScene s = reference_scene(packing, steps);
  int n = 0;
  const double full = measure(s, threads, repeats, n);
  std::printf("granudamp threads=%d particles=%d steps=%ld particle_steps_per_s=%.4g\n", threads,
              n, steps, full);
  if (effects) {
    DamperScene no_friction = s;
    no_friction.effects.friction = false;
    const double nf = measure(no_friction, threads, repeats, n);
    std::printf("granudamp-friction-off threads=%d particles=%d steps=%ld particle_steps_per_s=%.4g "
                "speedup=%.3f\n", threads, n, steps, nf, nf / full);
    DamperScene no_rotation = s;
    no_rotation.effects.rotation = false;
    const double nr = measure(no_rotation, threads, repeats, n);
    std::printf("granudamp-rotation-off threads=%d particles=%d steps=%ld particle_steps_per_s=%.4g "
                "speedup=%.3f\n", threads, n, steps, nr, nr / full);
  }
  return 0;
}
