#include "results/integrity.hpp"

#include <mutex>
#include <set>

#include "results/digest.hpp"

namespace granudamp::results::internal {

StoreFault fault_of(int sqlite_result_code) {
  switch (sqlite_result_code & 0xff) {
    case SQLITE_FULL:
      return StoreFault::disk_full;
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
      return StoreFault::damaged;
    case SQLITE_READONLY:
    case SQLITE_PERM:
      return StoreFault::read_only;
    default:
      return StoreFault::other;
  }
}

void register_checksum_function(sqlite3* db) {
  const auto sha256 = [](sqlite3_context* context, int, sqlite3_value** arguments) {
    const auto* bytes = static_cast<const char*>(sqlite3_value_blob(arguments[0]));
    const int size = sqlite3_value_bytes(arguments[0]);
    const std::string hex = sha256_hex(std::string_view(bytes ? bytes : "", size));
    sqlite3_result_text(context, hex.c_str(), static_cast<int>(hex.size()), SQLITE_TRANSIENT);
  };
  if (sqlite3_create_function(db, "granudamp_sha256", 1, SQLITE_UTF8 | SQLITE_DETERMINISTIC,
                              nullptr, sha256, nullptr, nullptr) != SQLITE_OK) {
    throw StoreError(std::string("cannot register granudamp_sha256: ") + sqlite3_errmsg(db));
  }
}

void check_structure_once(sqlite3* db, const std::string& path) {
  static std::mutex mutex;
  static std::set<std::string> checked;
  {
    const std::lock_guard lock(mutex);
    if (checked.count(path) != 0) return;
  }
  // The first ten problems are enough to name the damage; quick_check stops there.
  sqlite3_stmt* statement = nullptr;
  std::string found;
  int rc = sqlite3_prepare_v2(db, "PRAGMA quick_check(10)", -1, &statement, nullptr);
  while (rc == SQLITE_OK && (rc = sqlite3_step(statement)) == SQLITE_ROW) {
    const auto* line = reinterpret_cast<const char*>(sqlite3_column_text(statement, 0));
    const std::string text = line ? line : "";
    if (text != "ok") found += (found.empty() ? "" : "; ") + text;
    rc = SQLITE_OK;
  }
  sqlite3_finalize(statement);
  if (rc != SQLITE_DONE || !found.empty()) {
    if (found.empty()) found = sqlite3_errmsg(db);
    throw StoreError(path + ": the database file is damaged (PRAGMA quick_check: " + found +
                         "); restore it from a backup, or save what is readable with the "
                         "sqlite3 shell's .recover. The file was not changed",
                     StoreFault::damaged);
  }
  const std::lock_guard lock(mutex);
  checked.insert(path);
}

void check_checksum(const std::string& path, std::int64_t job_id, const char* what,
                    std::string_view bytes, std::string_view stored_sha256) {
  if (sha256_hex(bytes) == stored_sha256) return;
  throw StoreError(path + ": job " + std::to_string(job_id) + "'s stored " + what +
                       " does not match its checksum: the database file is damaged (a byte "
                       "changed on disk or by hand); it is not served. Restore the file from a "
                       "backup, or run the job again in a new store",
                   StoreFault::damaged);
}

}  // namespace granudamp::results::internal
