// The accuracy planner's cost model (docs/accuracy.md "Cost model"), measured: the quick
// scene (examples/scenes/quick.json, 6 mm lead on the lattice) at three granule counts,
// each run settling and shaking for 0.05 s each on one thread, timed in
// CPU seconds of this process (not wall time: on a shared machine the wall clock counts
// other people's work). The model is
//   cpu_s = steps x (seconds_per_step + granules / particle_steps_per_s),
// fitted by least squares to the median CPU time per step of each count. Prints one line
// per count, then
//   cost_model particle_steps_per_s=X seconds_per_step=Y runs=N
// which scripts/make_cost_model.sh writes into engine/cost_model.cpp.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <ctime>
#include <string>
#include <variant>
#include <vector>

#include "engine/io/scene_json.hpp"
#include "engine/simulate.hpp"

using namespace granudamp;

namespace {

double process_cpu_s() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The accuracy planner's cost model, measured in CPU seconds"};
  std::string scene_file = std::string(GRANUDAMP_SOURCE_DIR) + "/examples/scenes/quick.json";
  std::vector<double> fills = {0.1, 0.375, 1.0};
  // 0.05 s of settling lets the bed come into contact, as in a real job; 0.02 s left it
  // falling and under-predicted a real quick-scene job by a third (docs/accuracy.md).
  double simulated_s = 0.05;
  int repeats = 1;
  app.add_option("--scene", scene_file, "damper scene (default: examples/scenes/quick.json)");
  app.add_option("--fill-ratios", fills, "granules.fill_ratio of each count (default 0.1 0.375 1)");
  app.add_option("--simulated-s", simulated_s,
                 "settle_max_s and duration_s of each run (default 0.05 s each)");
  app.add_option("--repeats", repeats, "runs per count; the median is fitted (default 1)");
  CLI11_PARSE(app, argc, argv);

  std::vector<double> granules, seconds_per_step;
  for (const double fill : fills) {
    const std::string f = std::to_string(fill), t = std::to_string(simulated_s);
    const Scene loaded =
        io::load_scene(scene_file, {io::parse_override("granules.fill_ratio=" + f),
                                    io::parse_override("numerics.settle_max_s=" + t),
                                    io::parse_override("numerics.duration_s=" + t),
                                    // The measurement window must fit the run; it costs nothing.
                                    io::parse_override("numerics.steady_state_cycles=2")});
    const DamperScene& scene = std::get<DamperScene>(loaded);
    std::vector<double> per_step;
    int n = 0;
    long steps = 0;
    for (int k = 0; k < repeats; ++k) {
      RunOptions o;
      o.threads = 1;
      const double start = process_cpu_s();
      const DamperResult r = run_damper(scene, o);
      const double cpu_s = process_cpu_s() - start;
      steps = r.stats.steps;
      n = r.granule_count;
      per_step.push_back(cpu_s / static_cast<double>(steps));
    }
    const double m = median(per_step);
    std::printf("granules=%d steps=%ld cpu_s_per_step=%.4g particle_steps_per_cpu_s=%.4g\n", n,
                steps, m, n * static_cast<double>(steps) / (m * static_cast<double>(steps)));
    granules.push_back(n);
    seconds_per_step.push_back(m);
  }
  // Least squares of seconds_per_step = a + b x granules.
  const double k = static_cast<double>(granules.size());
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < granules.size(); ++i) {
    sx += granules[i];
    sy += seconds_per_step[i];
    sxx += granules[i] * granules[i];
    sxy += granules[i] * seconds_per_step[i];
  }
  const double b = (k * sxy - sx * sy) / (k * sxx - sx * sx);
  const double a = std::max(0.0, (sy - b * sx) / k);
  std::printf("cost_model particle_steps_per_s=%.4g seconds_per_step=%.4g runs=%d\n", 1.0 / b, a,
              static_cast<int>(k) * repeats);
  return 0;
}
