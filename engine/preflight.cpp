// check_runnable: the refusals a run makes before its first step, without the run.
#include <cstdint>
#include <map>
#include <mutex>
#include <tuple>

#include "packing.hpp"
#include "run_setup.hpp"
#include "simulate.hpp"

namespace granudamp {
namespace {

// How many sites the generator has for a link and granule size. A sweep checks every job
// and most share a geometry, so the answers are kept (a few hundred bytes each).
int packing_capacity(const DamperScene& s) {
  using Key = std::tuple<double, double, double, int, std::uint64_t>;
  static std::mutex mutex;
  static std::map<Key, int> known;
  const Key key{s.link.inner_diameter_m, s.link.length_m, s.granules.diameter_m,
                static_cast<int>(s.granules.packing), s.numerics.seed};
  {
    const std::lock_guard lock(mutex);
    if (const auto it = known.find(key); it != known.end()) return it->second;
  }
  const int capacity = static_cast<int>(
      packing_sites(s.link, s.granules.diameter_m, s.granules.packing, s.numerics.seed).size());
  const std::lock_guard lock(mutex);
  if (known.size() > 4096) known.clear();
  known.emplace(key, capacity);
  return capacity;
}

}  // namespace

void check_runnable(const DamperScene& scene) {
  bool has_granules = !scene.granules.packing_file.empty();
  if (!has_granules) has_granules = requested_granule_count(scene.granules, packing_capacity(scene)) > 0;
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
