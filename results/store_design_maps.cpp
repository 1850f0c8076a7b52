// The store's design maps (results/design_maps.hpp; schema version 13).
#include <string>
#include <vector>

#include "results/digest.hpp"
#include "results/store.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

namespace {

constexpr std::string_view kMapColumns =
    "id, identity, engine_version, map_json, map_sha256, created_unix_s";

StoredMap map_record(const Statement& row, const std::string& path) {
  StoredMap m;
  m.map_id = row.integer(0);
  m.identity = row.text(1);
  m.engine_version = row.text(2);
  m.map_json = row.text(3);
  if (sha256_hex(m.map_json) != row.text_view(4)) {
    throw StoreError(path + ": map " + std::to_string(m.map_id) +
                         "'s stored document does not match its checksum: the database file is "
                         "damaged (a byte changed on disk or by hand); it is not served. Restore "
                         "the file from a backup, or characterise the bed again in a new store",
                     StoreFault::damaged);
  }
  m.created_unix_s = row.real(5);
  return m;
}

}  // namespace

DesignMaps::Put DesignMaps::put(const std::string& identity, const std::string& engine_version,
                                const std::string& map_json) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement existing(impl_->db, "SELECT id FROM design_maps WHERE identity = ?1", impl_->path);
  existing.bind(1, identity);
  if (existing.step()) return {existing.integer(0), false};  // nothing to commit
  Statement(impl_->db,
            "INSERT INTO design_maps (identity, engine_version, map_json, map_sha256, "
            "created_unix_s) VALUES (?1, ?2, ?3, granudamp_sha256(?3), ?4)",
            impl_->path)
      .bind(1, identity)
      .bind(2, engine_version)
      .bind(3, map_json)
      .bind(4, now_unix_s())
      .run();
  const std::int64_t id = sqlite3_last_insert_rowid(impl_->db);
  transaction.commit();
  return {id, true};
}

std::optional<StoredMap> DesignMaps::map(std::int64_t map_id) {
  std::lock_guard lock(impl_->mutex);
  Statement row(impl_->db,
                "SELECT " + std::string(kMapColumns) + " FROM design_maps WHERE id = ?1",
                impl_->path);
  row.bind(1, map_id);
  if (!row.step()) return std::nullopt;
  return map_record(row, impl_->path);
}

std::optional<StoredMap> DesignMaps::map_with_identity(const std::string& identity) {
  std::lock_guard lock(impl_->mutex);
  Statement row(impl_->db,
                "SELECT " + std::string(kMapColumns) + " FROM design_maps WHERE identity = ?1",
                impl_->path);
  row.bind(1, identity);
  if (!row.step()) return std::nullopt;
  return map_record(row, impl_->path);
}

std::vector<StoredMap> DesignMaps::maps_after(std::int64_t after_id, int limit) {
  std::lock_guard lock(impl_->mutex);
  Statement row(impl_->db,
                "SELECT " + std::string(kMapColumns) +
                    " FROM design_maps WHERE id > ?1 ORDER BY id LIMIT ?2",
                impl_->path);
  row.bind(1, after_id).bind(2, limit);
  std::vector<StoredMap> list;
  while (row.step()) list.push_back(map_record(row, impl_->path));
  return list;
}

}  // namespace granudamp::results
