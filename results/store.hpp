#pragma once
// The results store: one SQLite file holding sweeps, their jobs, results and time series
// (docs/results.md). WAL mode, foreign keys on, busy_timeout set, schema versioned by
// PRAGMA user_version and migrated on open. Every method is one transaction: a process
// killed at any instant (kill -9) leaves either the state before or after the call.
//
// A Store is the open file; what it keeps is in six parts, each with its own interface:
// the job queue (queue(): sweeps, jobs, leases, listings), the results of finished jobs
// (results()), design optimisations (optimisations()), settled beds (settled_beds()), the
// checkpoints of unfinished jobs (checkpoints()) and the design maps of characterised beds
// (design_maps()).
// A layer that keeps a table of its own in the file (the server's idempotency keys) runs
// its SQL through in_transaction.
//
// Safe to use from several threads and processes at once, one Store object per thread
// (a Store shared by threads is safe too, its calls taking turns). Every failure is a
// StoreError naming the file.
#include <sqlite3.h>

#include <functional>
#include <memory>
#include <string>

#include "results/checkpoints.hpp"
#include "results/design_maps.hpp"
#include "results/error.hpp"
#include "results/job_queue.hpp"
#include "results/job_results.hpp"
#include "results/optimisations.hpp"
#include "results/records.hpp"
#include "results/settled_beds.hpp"
#include "results/status.hpp"

namespace granudamp::results {

class Store {
 public:
  enum class Access {
    read_write,  // create if needed, migrate, write
    // Reads only: nothing in the file or its directory is written (a store on a read-only
    // disk or in a directory this user cannot write); a store that needs migrating is
    // refused. Writing methods fail with StoreError.
    read_only,
  };
  // Opens (creating if needed) and migrates to the current schema version.
  explicit Store(const std::string& path, Access access = Access::read_write);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  static int schema_version();
  const std::string& path() const;

  JobQueue& queue() { return queue_; }
  JobResults& results() { return results_; }
  Optimisations& optimisations() { return optimisations_; }
  SettledBeds& settled_beds() { return settled_beds_; }
  Checkpoints& checkpoints() { return checkpoints_; }
  DesignMaps& design_maps() { return design_maps_; }

  // For a layer that keeps a table of its own in this file: runs `f` on the connection
  // under this Store's lock, inside one transaction (a read for Access::read_only, else a
  // write) that commits when f returns and rolls back if it throws. f runs its own SQL
  // (results/statement.hpp); the table is its own.
  void in_transaction(Access access, const std::function<void(sqlite3*)>& f);

 private:
  std::unique_ptr<internal::Connection> connection_;
  JobQueue queue_;
  JobResults results_;
  Optimisations optimisations_;
  SettledBeds settled_beds_;
  Checkpoints checkpoints_;
  DesignMaps design_maps_;
};

}  // namespace granudamp::results
