// Settled beds (results/settled_beds.hpp).
#include <string>
#include <vector>

#include "results/store.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

void SettledBeds::put(const std::string& settle_key, const std::string& blob) {
  std::lock_guard lock(impl_->mutex);
  Statement(impl_->db,
            "INSERT INTO settled_beds (settle_key, blob, created_unix_s) VALUES (?1, ?2, ?3) "
            "ON CONFLICT (settle_key) DO NOTHING",
            impl_->path)
      .bind(1, settle_key)
      .bind_blob(2, blob)
      .bind(3, now_unix_s())
      .run();
}

std::optional<std::string> SettledBeds::find(const std::string& settle_key) {
  std::lock_guard lock(impl_->mutex);
  Statement bed(impl_->db, "SELECT blob FROM settled_beds WHERE settle_key = ?1", impl_->path);
  bed.bind(1, settle_key);
  if (!bed.step()) return std::nullopt;
  return bed.blob(0);
}

}  // namespace granudamp::results
