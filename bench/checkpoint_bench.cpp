// What a checkpoint costs on a real scene: its size, the time to encode it and the time
// to keep it in a store (Checkpoints::put, one transaction), and the share of the run
// that costs at a checkpoint interval. Runs the scene's settling for 512 steps, takes
// the checkpoint due at step 513, and stops (docs/reliability.md "Checkpoints" has the
// figures for examples/scenes/paper-calibrated.json).
//
//   checkpoint_bench SCENE.json [THREADS] [INTERVAL_S]
//
// A settling checkpoint holds what an excitation's does but the samples and the series
// so far; their size at the end of the excitation is printed beside it (8 bytes a
// number, as they are kept).
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "engine/io/scene_json.hpp"
#include "engine/simulate.hpp"
#include "results/store.hpp"

using namespace granudamp;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: checkpoint_bench SCENE.json [THREADS] [INTERVAL_S]\n");
    return 2;
  }
  const DamperScene scene = std::get<DamperScene>(io::load_scene(argv[1]));
  const int threads = argc > 2 ? std::stoi(argv[2]) : 1;
  const double interval_s = argc > 3 ? std::stod(argv[3]) : 300;

  const std::filesystem::path db =
      std::filesystem::temp_directory_path() / ("checkpoint_bench_" + std::to_string(getpid()));
  std::filesystem::remove(db);
  results::Store store(db.string());
  const auto sweep = store.queue().create_sweep(
      "bench", "{}", {results::NewJob{"bench", io::canonical_scene_json(scene), "", {}, 0, 0, std::nullopt}});
  const auto job = store.queue().claim_job("bench", 3600, sweep);

  std::atomic<bool> cancel{false};
  int polls = 0;
  Clock::time_point first_poll, due_at;
  double encode_s = 0, put_s = 0, steps_s = 0;
  std::size_t bytes = 0;
  long step = 0;
  std::size_t granules = 0;
  CheckpointOptions c;
  c.identity = "bench";
  c.due = [&](bool) {
    const Clock::time_point now = Clock::now();
    if (++polls == 1) first_poll = now;
    if (polls < 3) return false;
    steps_s = std::chrono::duration<double>(now - first_poll).count() / 512;
    due_at = now;
    return true;
  };
  c.write = [&](const std::string& blob, const CheckpointInfo& info) {
    const Clock::time_point encoded = Clock::now();
    encode_s = std::chrono::duration<double>(encoded - due_at).count();
    store.checkpoints().put(job->job_id, "bench", {blob, info.phase, info.step, "", 0});
    put_s = std::chrono::duration<double>(Clock::now() - encoded).count();
    bytes = blob.size();
    step = info.step;
    cancel = true;
  };
  RunOptions options;
  options.threads = threads;
  options.cancel = &cancel;
  options.checkpoint = &c;
  options.on_snapshot = [&](const Snapshot& snap) { granules = snap.radius_m->size(); };
  const Clock::time_point started = Clock::now();
  try {
    settle_damper(scene, options);
  } catch (const Cancelled&) {
  }
  const double total_s = std::chrono::duration<double>(Clock::now() - started).count();
  std::filesystem::remove(db);
  std::filesystem::remove(db.string() + "-wal");
  std::filesystem::remove(db.string() + "-shm");
  if (bytes == 0) {
    std::fprintf(stderr, "checkpoint_bench: the settling ended before its third poll\n");
    return 1;
  }
  const double dt = scene.numerics.time_step_s.value_or(time_step_bounds(scene).auto_time_step_s);
  const double excite_steps = scene.numerics.duration_s / dt;
  const double samples = excite_steps / std::max(1.0, std::round(1.0 / scene.excitation.frequency_Hz / 64 / dt));
  const double series = scene.numerics.duration_s / scene.output.sample_interval_s;
  const double measurement_bytes = 8 * (6 * samples + 6 * series);
  const double cost_s = encode_s + put_s;
  std::printf("%zu granules; checkpoint at step %ld: %zu bytes; encode %.4f s, store put %.4f s; "
              "a step %.3g s (%d threads); run so far %.1f s\n",
              granules, step, bytes, encode_s, put_s, steps_s, threads, total_s);
  std::printf("an excitation's samples and series at its end add %.0f bytes (%.0f samples, "
              "%.0f series rows)\n",
              measurement_bytes, samples, series);
  std::printf("share of the run at one checkpoint every %.0f s: %.4f %%; 2 %% at one every %.1f s\n",
              interval_s, 100 * cost_s / interval_s, cost_s / 0.02);
  return 0;
}
