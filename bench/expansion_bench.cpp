// What it costs to turn a sweep description into jobs: load_sweep (read, check every axis
// value through the scene loader), expand (one complete scene, canonical JSON and identity
// per job) and check_runnable (the engine's pre-run refusals), as `granudamp sweep` does
// before it queues anything. The sweep is SIDE x SIDE points of granules.mass_kg and
// excitation.frequency_Hz over examples/scenes/quick.json (a scene file, not inline, so
// that what the loader reads from disk counts). Prints the median of RUNS runs of each
// step in ms and the jobs expanded per second (docs/sweeps.md "What expansion costs").
//
//   build/bench/expansion_bench [SIDE=100] [RUNS=5]
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "sweeper/sweeps/sweep.hpp"

namespace {

using Clock = std::chrono::steady_clock;

double median(std::vector<double> values) {
  std::sort(values.begin(), values.end());
  const std::size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

}  // namespace

int main(int argc, char** argv) {
  const int side = argc > 1 ? std::atoi(argv[1]) : 100;
  const int runs = argc > 2 ? std::atoi(argv[2]) : 5;
  if (side < 1 || runs < 1) {
    std::fprintf(stderr, "usage: expansion_bench [SIDE>=1] [RUNS>=1]\n");
    return 2;
  }
  const std::filesystem::path scene = std::filesystem::absolute(
      std::filesystem::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes" / "quick.json");
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("expansion_bench_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / "sweep.json";
  {
    std::ofstream out(file);
    out << "{\"name\": \"expansion-bench\", \"scene\": \"" << scene.string()
        << "\", \"max_jobs\": " << side * side << ", \"axes\": ["
        << "{\"path\": \"granules.mass_kg\", \"start\": 0.1, \"stop\": 1.0, \"num\": " << side
        << "}, {\"path\": \"excitation.frequency_Hz\", \"start\": 170, \"stop\": 290, \"num\": "
        << side << "}]}\n";
  }
  std::vector<double> load_ms, expand_ms, check_ms;
  std::size_t jobs_made = 0;
  for (int r = 0; r < runs; ++r) {
    auto start = Clock::now();
    const granudamp::sweeper::Sweep sweep = granudamp::sweeper::load_sweep(file);
    load_ms.push_back(ms_since(start));
    start = Clock::now();
    const std::vector<granudamp::sweeper::Job> jobs = granudamp::sweeper::expand(sweep);
    expand_ms.push_back(ms_since(start));
    start = Clock::now();
    granudamp::sweeper::check_runnable(sweep, jobs);
    check_ms.push_back(ms_since(start));
    jobs_made = jobs.size();
  }
  std::filesystem::remove_all(dir);
  const double total_ms = median(load_ms) + median(expand_ms) + median(check_ms);
  std::printf("expansion of a %zu-job sweep (%d x %d, quick.json as a file), median of %d runs\n",
              jobs_made, side, side, runs);
  std::printf("  load_sweep      %9.1f ms\n", median(load_ms));
  std::printf("  expand          %9.1f ms\n", median(expand_ms));
  std::printf("  check_runnable  %9.1f ms\n", median(check_ms));
  std::printf("  total           %9.1f ms  (%.0f jobs/s)\n", total_ms,
              static_cast<double>(jobs_made) / (total_ms / 1000));
  return 0;
}
