#pragma once
// Settled beds shared among jobs (docs/sweeps.md "Settle sharing"). Jobs whose
// settle_key agrees settle identically (engine settle_inputs()), so a bed is settled once:
// kept in this process's memory and in the store, so that a resumed or second process
// reuses it too.
#include <cstddef>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>

#include "engine/simulate.hpp"
#include "results/store.hpp"

namespace granudamp::sweeper {

// A bed as bytes for Store::put_settled_bed: versioned, little-endian, every double bit
// for bit, so that a bed read back excites exactly as the one settled. Decoding a blob of
// another version or a damaged one throws Error.
std::string encode_settled_bed(const SettledBed& bed);
SettledBed decode_settled_bed(std::string_view blob);

class SettledBedCache {
 public:
  // The bed for `key`: from memory, else from `store`, else `settle()` now (and put in
  // the store). While one thread settles a key, others asking for it wait for that bed.
  // If settle() throws (cancelled, failed), nothing is kept and the next caller settles.
  std::shared_ptr<const SettledBed> get(const std::string& key, results::Store& store,
                                        const std::function<SettledBed()>& settle);

  struct Counts {
    int settled = 0, from_store = 0, from_memory = 0;
  };
  Counts counts() const;

 private:
  struct Entry {
    std::mutex settling;  // held while the bed is looked up in the store or settled
    std::shared_ptr<const SettledBed> bed;
  };
  // Beds kept in memory at most; older ones are dropped (the store still has them).
  static constexpr std::size_t kMaxInMemory = 64;
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<Entry>> entries_;
  Counts counts_;
};

}  // namespace granudamp::sweeper
