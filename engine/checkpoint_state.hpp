#pragma once
// The state of a damper run's loops at a step boundary (internal to the engine): what
// run_damper.cpp's settle and excitation loops hold, written into a checkpoint and
// restored from one (engine/checkpoint.hpp has the promise).
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "checkpoint.hpp"
#include "run_setup.hpp"
#include "simulate.hpp"
#include "steady_stop.hpp"
#include "stepper.hpp"
#include "world.hpp"

namespace granudamp {

// The excitation loop's link samples, one every `stride` steps.
struct Samples {
  std::vector<double> t, z1, z2, floor, ceiling, wall;
  // Wall forces and the drive z2 are averaged over the same steps of each sample, so
  // the averaging delays both alike and the apparent mass's phase carries no lag (a z2
  // taken at the sample's end would lead the averaged forces by half a sample, pi/64 rad).
  double acc_floor = 0, acc_ceiling = 0, acc_wall = 0, acc_z2 = 0;
  int acc_n = 0;
};

// A loop's state by reference: what a checkpoint is written from and restored into.
// The excitation's samples, series and stop rule are null while settling.
struct LoopState {
  World& world;
  LinkOscillator& link;
  Stepper& stepper;
  Samples* samples = nullptr;
  std::vector<SeriesSample>* series = nullptr;
  std::optional<SteadyStop>* steady_stop = nullptr;  // empty inside: no numerics.stop
};

// A checkpoint to continue a phase from, its checks passed.
struct ResumePoint {
  // The bed the phase runs on as the checkpoint has it: granules (positions, velocities
  // and spins at the checkpoint, radii), the settle report and the settle phase's steps,
  // end time and wall time. Its contact list is empty: restore() brings the histories.
  SettledBed bed;
  long next_k = 0;                // the loop counter to continue from
  double wall_time_before_s = 0;  // wall time the phase had taken at the checkpoint
  std::string state;              // the rest, for restore()
};

// The checkpoint of options.checkpoint->resume if it is of `phase` ("settle" or
// "excite") and passes its checks; one that fails them is reported to on_dropped. A
// checkpoint of the other phase is not this phase's business: nullopt, nothing said.
std::optional<ResumePoint> resume_point(const RunOptions& options, std::string_view phase);

// Run options whose checkpoint to resume from has been checked once, for a run that goes
// through both phases: one that fails its checks is reported to on_dropped here and left
// out, so that each phase does not report it again.
class CheckedResume {
 public:
  explicit CheckedResume(const RunOptions& options);
  const RunOptions& options() const { return options_; }
  CheckedResume(const CheckedResume&) = delete;
  CheckedResume& operator=(const CheckedResume&) = delete;

 private:
  RunOptions options_;
  CheckpointOptions checkpoint_;
};

// Overwrites a loop's state, built by build_damper_world from point.bed, with the
// checkpoint's. Throws Error if the checkpoint does not fit the world (another granule
// count or radii, another wall count), which a checkpoint of this identity never does.
void restore(const ResumePoint& point, const LoopState& state);

// Writes the checkpoints of one phase when options.checkpoint says one is due.
class CheckpointWriter {
 public:
  // `bed`: the bed the phase started from (its settle report, steps and wall time go into
  // every checkpoint); `wall_time_before_s`: the phase's wall time before this process.
  CheckpointWriter(const RunOptions& options, std::string_view phase, const SettledBed& bed,
                   double wall_time_before_s);
  // At the step boundary after loop step k, around the loop's RunClock::tick: every 256
  // k (the steps at which tick looks at the cancel flag) a checkpoint if one is due,
  // asked with cancelling = true when tick throws Cancelled, so that a stop raised at any
  // instant is seen by both alike. `clock`: the phase's, for its wall time here.
  template <class Tick>
  void around_tick(long k, const RunClock& clock, const LoopState& state, Tick&& tick) {
    if (options_.checkpoint == nullptr || k % 256 != 0) return tick();
    try {
      tick();
    } catch (const Cancelled&) {
      poll(k, clock.elapsed_s(), state, true);
      throw;
    }
    poll(k, clock.elapsed_s(), state, false);
  }

 private:
  void poll(long k, double elapsed_s, const LoopState& state, bool cancelling);
  const RunOptions& options_;
  std::string phase_;
  const SettledBed& bed_;
  double wall_time_before_s_;
};

}  // namespace granudamp
