// check_runnable: the refusals a run makes before its first step, without the run.

#include "packing.hpp"
#include "run_setup.hpp"
#include "simulate.hpp"

namespace granudamp {

void check_runnable(const DamperScene& scene) {
  bool has_granules = !scene.granules.packing_file.empty();
  if (!has_granules) has_granules = requested_granule_count(scene) > 0;
  if (!has_granules) return;  // the closed form: no step to check
  RunStats stats;
  const double dt = choose_time_step(scene.numerics, time_step_bounds(scene), stats);
  excitation_sampling(scene, dt);  // the excitation holds a measurement window
}

void check_runnable(const ParticleScene& scene) {
  RunStats stats;
  choose_time_step(scene.numerics, time_step_bounds(scene), stats);
}

}  // namespace granudamp
