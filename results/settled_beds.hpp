#pragma once
// The store's settled beds (Store::settled_beds()): beds settled once and shared by the
// jobs whose settle inputs match (docs/results.md "Reuse and resume").
#include <optional>
#include <string>

#include "results/store_part.hpp"

namespace granudamp::results {

class SettledBeds : public internal::StorePart {
 public:
  // Beds are opaque blobs keyed by settle_key. The first bed put under a key is kept:
  // beds with the same key are the same by construction.
  void put(const std::string& settle_key, const std::string& blob);
  std::optional<std::string> find(const std::string& settle_key);

 private:
  friend class Store;
  using StorePart::StorePart;
};

}  // namespace granudamp::results
