#pragma once
// Checkpoints of a damper run: its whole state at a step boundary, as bytes, so that a
// run killed at any instant continues from its last checkpoint and ends with the result
// of a run never interrupted, bit for bit (docs/reliability.md "Checkpoints").
//
// What a checkpoint holds is everything the rest of the run depends on: positions,
// velocities, spins, the forces of the last evaluation and the velocities they were
// evaluated at, every contact history (tangential displacement, last overlap, the active
// flag) of granule pairs and walls, the neighbour list with its reference positions and
// build count (so it is rebuilt at the same steps and the force loop's thread blocks are
// the same), the link oscillator, the energy ledger and the last step's tally, the phase
// (settle or excite) and its loop counter, the measurement samples and the series so far,
// the steady-state stop rule's windows (numerics.stop), and the wall time spent. There is no random generator to keep: a run draws random
// numbers only while placing its granules, before its first step.
//
// Bit for bit holds for the same thread count (the force loop's sums run in thread
// blocks). With another count the run continues from the same state but its forces are
// summed in another order: results then differ as two fresh runs with those counts do.
//
// A checkpoint carries the engine version, the identity of the run it belongs to (a
// job's identity: its canonical scene and the engine's model version) and a checksum
// over all of it. One that fails any check is never half used: the run starts from its
// first step instead.
#include <functional>
#include <string>
#include <string_view>

namespace granudamp {

struct CheckpointInfo {
  std::string phase;  // "settle" or "excite"
  long step = 0;      // engine steps done when it was written, settling's included
};

struct CheckpointOptions {
  // The run's identity; a checkpoint written under another one is refused.
  std::string identity;
  // Asked at a step boundary every 256 steps: true writes a checkpoint now. `cancelling`
  // says the run's cancel flag is raised and the run stops at this step (Cancelled), so a
  // checkpoint wanted when a worker is told to stop (SIGTERM) is written here.
  std::function<bool(bool cancelling)> due;
  // Receives each checkpoint; it should keep it whole or not at all.
  std::function<void(const std::string& blob, const CheckpointInfo& info)> write;
  // A checkpoint to continue from ("": from the start). One that fails its checks is not
  // used: on_dropped hears why and the run starts from its first step.
  std::string resume;
  std::function<void(const std::string& why)> on_dropped;
};

// The checked header of a checkpoint: its format, length and checksum, the engine version
// that wrote it and the identity it belongs to. Throws Error saying which check failed.
CheckpointInfo read_checkpoint_info(std::string_view blob, std::string_view identity);

}  // namespace granudamp
