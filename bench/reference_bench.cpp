// Speed on the reference scene of bench/lammps/ (bench.in): the LAMMPS-settled
// bed of 14,919 lead spheres in the 40 mm x 300 mm tube, the tube driven axially at
// 230 Hz, 4.69 um, dt = 1e-6 s, Hertz + Mindlin + Tsuji (e = 0.04, tension allowed as in
// LAMMPS), mu = 0.3, skin 0.3 mm. Each configuration's bed is settled once, untimed; the
// timed figure is the excitation of --steps steps. Prints one line per configuration:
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

DamperScene reference_scene(const std::string& packing, long steps, int granules, double settle_s) {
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
  s.numerics.settle_max_s = settle_s;
  if (packing.empty()) {
    // A lattice bed of the asked count at a solid fraction of about 0.4 in the 40 mm bore.
    const double r = 0.5 * s.granules.diameter_m;
    const double granule_m3 = 4.0 / 3.0 * 3.141592653589793 * r * r * r;
    const double bore_m2 =
        3.141592653589793 * 0.25 * s.link.inner_diameter_m * s.link.inner_diameter_m;
    s.granules.count = granules;
    s.link.length_m = granules * granule_m3 / (0.4 * bore_m2);
  }
  return s;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The excitation alone is timed, from a bed settled once per configuration: LAMMPS's
// figure (bench/lammps/run.sh) is its run loop from the settled restart too, and the
// settling of a --granules lattice bed (falling, with few contacts) would otherwise weigh
// more than the timed steps.
double run_once(const DamperScene& s, const SettledBed& bed, int threads, int& particles) {
  RunOptions o;
  o.threads = threads;
  const DamperResult r = run_damper_from(s, bed, o);
  particles = r.granule_count;
  return r.stats.particle_steps_per_s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"granudamp speed on the LAMMPS reference scene"};
  std::string packing;
  long steps = 10000;
  int threads = 2, repeats = 3, granules = 0;
  double settle_s = 0.3;
  bool effects = false;
  auto* from_file =
      app.add_option("--packing", packing, "settled bed: LAMMPS dump 'id x y z radius'");
  app.add_option("--granules", granules,
                 "instead of --packing: a lattice bed of this many granules")
      ->excludes(from_file)
      ->check(CLI::Range(1, 10000000));
  app.add_option("--settle-s", settle_s,
                 "with --granules: settling time before the timed steps (s)");
  app.add_option("--steps", steps, "time steps per run");
  app.add_option("--threads", threads, "OpenMP threads");
  app.add_option("--repeats", repeats, "runs per configuration (the median is printed)");
  app.add_flag("--effects", effects, "also time friction off, rotation off and no damping");
  CLI11_PARSE(app, argc, argv);
  if (packing.empty() && granules == 0) {
    std::fprintf(stderr, "--packing FILE or --granules N is required\n");
    return 2;
  }

  struct Config {
    const char* name;
    DamperScene scene;
    std::vector<double> rates;
    SettledBed bed;
  };
  const DamperScene full = reference_scene(packing, steps, granules, settle_s);
  std::vector<Config> configs{{"granudamp", full, {}, {}}};
  if (effects) {
    configs.push_back({"granudamp-friction-off", full, {}, {}});
    configs.back().scene.effects.friction = false;
    configs.push_back({"granudamp-rotation-off", full, {}, {}});
    configs.back().scene.effects.rotation = false;
    configs.push_back({"granudamp-damping-off", full, {}, {}});
    configs.back().scene.granules.material.restitution = 1.0;  // alpha = 0
  }
  for (Config& c : configs) {
    RunOptions o;
    o.threads = threads;
    c.bed = settle_damper(c.scene, o);
  }
  int n = 0;
  for (int k = 0; k < repeats; ++k) {
    for (Config& c : configs) {
      c.rates.push_back(run_once(c.scene, c.bed, threads, n));
      std::fprintf(stderr, "# %s run %d: particle_steps_per_s=%.4g\n", c.name, k + 1,
                   c.rates.back());
    }
  }
  const double base = median(configs[0].rates);
  for (const Config& c : configs) {
    const double rate = median(c.rates);
    std::printf("%s threads=%d particles=%d steps=%ld particle_steps_per_s=%.4g", c.name, threads,
                n, steps, rate);
    if (&c != &configs[0]) std::printf(" speedup=%.3f", rate / base);
    std::printf("\n");
  }
  return 0;
}
