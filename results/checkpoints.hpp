#pragma once
// The store's checkpoints (Store::checkpoints()): each job's latest checkpoint of its
// engine state (engine/checkpoint.hpp), so that a job claimed again after its worker died
// resumes from it instead of from its first step (docs/reliability.md "Checkpoints"). At
// most one row a job: a new checkpoint replaces the job's last, in one transaction, so a
// process killed while writing leaves the last whole one. A job's row is deleted when its
// result is stored (or when it fails, or another job's result with its identity makes it
// reused), so the table holds at most one checkpoint for each unfinished job.
#include <cstdint>
#include <optional>
#include <string>

#include "results/store_part.hpp"

namespace granudamp::results {

struct StoredCheckpoint {
  std::string blob;    // opaque to the store; the engine checks its own checksum
  std::string phase;   // "settle" or "excite"
  long step = 0;       // engine steps it had done
  std::string worker;  // who wrote it
  double written_unix_s = 0;
};

class Checkpoints : public internal::StorePart {
 public:
  // Keeps `checkpoint` as the job's latest (its worker and time are set here), replacing
  // the one before, while `worker` holds the job's lease: false, and nothing written, if
  // the job is not running under `worker` (a worker whose lease was taken over must not
  // overwrite the new holder's checkpoint).
  bool put(std::int64_t job_id, const std::string& worker, const StoredCheckpoint& checkpoint);
  std::optional<StoredCheckpoint> find(std::int64_t job_id);
  // The job's latest checkpoint as find gives it but without its blob (empty): what a
  // listing shows (when, which phase, which step), without reading megabytes.
  std::optional<StoredCheckpoint> describe(std::int64_t job_id);

 private:
  friend class Store;
  using StorePart::StorePart;
};

}  // namespace granudamp::results
