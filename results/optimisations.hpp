#pragma once
// The store's design optimisations (Store::optimisations(); schema version 4,
// docs/optimise.md): one row per optimisation and one per evaluated design point. The
// optimisation logic is the sweeper's (sweeper/optimise/optimisation.hpp); this keeps the rows.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "results/optimisation_records.hpp"
#include "results/status.hpp"
#include "results/store_part.hpp"

namespace granudamp::results {

class Optimisations : public internal::StorePart {
 public:
  // Creates an optimisation (status queued), or returns the one with the same name and
  // description hash (sha256_hex of description_json, byte for byte): resume.
  std::int64_t create_optimisation(const std::string& name, const std::string& description_json);
  std::optional<OptimisationRecord> optimisation(std::int64_t optimisation_id);
  // At most `limit` optimisations with ids above `after_id`, in id order: a page of a listing.
  std::vector<OptimisationRecord> optimisations_after(std::int64_t after_id, int limit);
  // Raises the cancel flag that a running optimisation watches (it stops within a second
  // and ends cancelled); a queued one becomes cancelled at once. False if there is no such
  // optimisation or it has already ended (succeeded, failed).
  bool cancel_optimisation(std::int64_t optimisation_id);
  bool optimisation_cancelled(std::int64_t optimisation_id);
  // The status and, for an end state, the error ("" for none) and the finish time; running
  // sets the start time. Does not overwrite a cancelled optimisation's status.
  void set_optimisation_status(std::int64_t optimisation_id, JobStatus status,
                               const std::string& error = "");
  void set_optimisation_base(std::int64_t optimisation_id, const std::string& base_json);
  // Stores one evaluation (replacing a row with the same number) and, if it is marked
  // new_best, makes it the optimisation's best.
  void put_iteration(const IterationRecord& iteration);
  // Forgets evaluations `from_evaluation` and later (a history that took another path).
  void delete_iterations_from(std::int64_t optimisation_id, int from_evaluation);
  std::vector<IterationRecord> iterations(std::int64_t optimisation_id);

 private:
  friend class Store;
  using StorePart::StorePart;
};

}  // namespace granudamp::results
