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

namespace {

constexpr std::string_view kRequestColumns =
    "id, identity, bed_json, grid_json, status, map_id, error, created_unix_s, started_unix_s, "
    "finished_unix_s";

MapRequest request_record(const Statement& row) {
  MapRequest r;
  r.request_id = row.integer(0);
  r.identity = row.text(1);
  r.bed_json = row.text(2);
  r.grid_json = row.text(3);
  r.status = row.text(4);
  r.map_id = row.integer(5);
  r.error = row.text(6);
  r.created_unix_s = row.real(7);
  r.started_unix_s = row.real(8);
  r.finished_unix_s = row.real(9);
  return r;
}

}  // namespace

DesignMaps::Queued DesignMaps::queue_request(const std::string& identity, const std::string& bed_json,
                                             const std::string& grid_json) {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement open(impl_->db,
                 "SELECT id FROM map_requests WHERE identity = ?1 AND status IN ('queued', 'running')",
                 impl_->path);
  open.bind(1, identity);
  if (open.step()) return {open.integer(0), false};
  Statement(impl_->db,
            "INSERT INTO map_requests (identity, bed_json, grid_json, created_unix_s) "
            "VALUES (?1, ?2, ?3, ?4)",
            impl_->path)
      .bind(1, identity)
      .bind(2, bed_json)
      .bind(3, grid_json)
      .bind(4, now_unix_s())
      .run();
  const std::int64_t id = sqlite3_last_insert_rowid(impl_->db);
  transaction.commit();
  return {id, true};
}

std::optional<MapRequest> DesignMaps::request(std::int64_t request_id) {
  std::lock_guard lock(impl_->mutex);
  Statement row(impl_->db,
                "SELECT " + std::string(kRequestColumns) + " FROM map_requests WHERE id = ?1",
                impl_->path);
  row.bind(1, request_id);
  if (!row.step()) return std::nullopt;
  return request_record(row);
}

std::optional<MapRequest> DesignMaps::claim_request() {
  std::lock_guard lock(impl_->mutex);
  Transaction transaction(impl_->db, impl_->path, Transaction::write);
  Statement row(impl_->db,
                "UPDATE map_requests SET status = 'running', started_unix_s = ?1 WHERE id = "
                "(SELECT id FROM map_requests WHERE status = 'queued' ORDER BY id LIMIT 1) "
                "RETURNING " + std::string(kRequestColumns),
                impl_->path);
  row.bind(1, now_unix_s());
  if (!row.step()) return std::nullopt;
  MapRequest claimed = request_record(row);
  row.run();
  transaction.commit();
  return claimed;
}

void DesignMaps::finish_request(std::int64_t request_id, std::int64_t map_id) {
  std::lock_guard lock(impl_->mutex);
  Statement(impl_->db,
            "UPDATE map_requests SET status = 'succeeded', map_id = ?2, finished_unix_s = ?3 "
            "WHERE id = ?1 AND status = 'running'",
            impl_->path)
      .bind(1, request_id)
      .bind(2, map_id)
      .bind(3, now_unix_s())
      .run();
}

void DesignMaps::fail_request(std::int64_t request_id, const std::string& error) {
  std::lock_guard lock(impl_->mutex);
  Statement(impl_->db,
            "UPDATE map_requests SET status = 'failed', error = ?2, finished_unix_s = ?3 "
            "WHERE id = ?1 AND status = 'running'",
            impl_->path)
      .bind(1, request_id)
      .bind(2, error)
      .bind(3, now_unix_s())
      .run();
}

void DesignMaps::requeue_requests() {
  std::lock_guard lock(impl_->mutex);
  Statement(impl_->db,
            "UPDATE map_requests SET status = 'queued', started_unix_s = NULL "
            "WHERE status = 'running'",
            impl_->path)
      .run();
}

}  // namespace granudamp::results
