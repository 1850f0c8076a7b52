// The store's file (results/store.hpp): opening and migrating it (internal::Connection), and
// the Store that hands out its parts. The parts are in store_queue.cpp, store_queries.cpp,
// store_slurm.cpp (the job queue), store_results.cpp, store_sweep_columns.cpp,
// store_transfer.cpp (results), store_optimisations.cpp, store_settled_beds.cpp and
// store_design_maps.cpp.
#include "results/store.hpp"

#include <sqlite3.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <string_view>
#include <thread>

#include "results/fields.hpp"
#include "results/schema.hpp"
#include "results/store_internal.hpp"

namespace granudamp::results {

using namespace internal;

namespace {

// SQLite's busy handler: try again after a millisecond, for up to kBusyTimeout_ms.
// sqlite3_busy_timeout's own waits grow to 100 ms, which makes a writer that just missed
// the lock wait long after it is free.
int retry_soon(void*, int tries_so_far) {
  if (tries_so_far >= kBusyTimeout_ms) return 0;
  std::this_thread::sleep_for(std::chrono::milliseconds(1));
  return 1;
}

}  // namespace

const char* to_string(JobStatus status) {
  return kStatusNames[static_cast<int>(status)];
}

Connection::Connection(const std::string& file, Store::Access access) : path(file) {
  const bool read_only = access == Store::Access::read_only;
  // A WAL store is read through its -shm file, which SQLite must create when it is
  // missing. Where it cannot (a read-only disk or directory) and none exists, no process
  // can be writing the store, so it is opened immutable: read as the file stands.
  const std::string shm = file + "-shm";
  const std::string directory = std::filesystem::path(file).parent_path().empty()
                                    ? std::string(".")
                                    : std::filesystem::path(file).parent_path().string();
  const bool immutable = read_only && ::access(shm.c_str(), F_OK) != 0 &&
                         ::access(directory.c_str(), W_OK) != 0;
  std::string uri = "file:";
  for (const char c : file) {
    if (c == '%' || c == '?' || c == '#') {
      char escaped[4];
      std::snprintf(escaped, sizeof escaped, "%%%02X", static_cast<unsigned char>(c));
      uri += escaped;
    } else {
      uri += c;
    }
  }
  uri += "?immutable=1";
  const int rc = sqlite3_open_v2(
      immutable ? uri.c_str() : file.c_str(), &db,
      (read_only ? SQLITE_OPEN_READONLY : SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE) |
          SQLITE_OPEN_EXRESCODE | (immutable ? SQLITE_OPEN_URI : 0),
      nullptr);
  if (rc != SQLITE_OK) {
    const std::string message = db ? sqlite3_errmsg(db) : sqlite3_errstr(rc);
    sqlite3_close_v2(db);
    db = nullptr;
    throw StoreError(file + ": cannot open the results database: " + message);
  }
  try {
    sqlite3_busy_handler(db, retry_soon, nullptr);
    internal::register_checksum_function(db);
    internal::check_structure_once(db, path);
    // Read-only checks first, in one snapshot (another process may be migrating the file
    // this instant): a file this code must refuse is left exactly as it was
    // (journal_mode=WAL below would rewrite its header).
    {
      Transaction snapshot(db, path, Transaction::read);
      const std::int64_t version = pragma_integer("user_version");
      const int current = Store::schema_version();
      if (version > current) {
        throw StoreError(file + ": schema version " + std::to_string(version) +
                         " is newer than this granudamp understands (" + std::to_string(current) +
                         "); it was written by a newer granudamp: use that, or another --db "
                         "file. The file was not changed");
      }
      if (version == 0 && Statement(db, "SELECT 1 FROM sqlite_schema LIMIT 1", path).step()) {
        throw StoreError(file +
                         ": an SQLite database that is not a granudamp store (it has tables but "
                         "no schema version); choose another --db file. The file was not changed");
      }
      if (read_only && version < current) {
        throw StoreError(file + ": schema version " + std::to_string(version) +
                         " is older than this granudamp's (" + std::to_string(current) +
                         ") and a read-only open cannot migrate it; open it once where it can "
                         "be written (granudamp sweep or serve). The file was not changed");
      }
      snapshot.commit();
    }
    if (read_only) return;  // a WAL store is read as it is, without its -shm if need be
    enter_wal_mode();
    // FULL: a commit is on disk before the call returns, so a finished result survives a
    // power cut as well as a kill -9. One fsync per call, small beside a job's run time.
    exec("PRAGMA synchronous = FULL", "setting synchronous");
    migrate();
    remake_results_view_if_stale();
    exec("PRAGMA foreign_keys = ON", "enabling foreign keys");
    if (pragma_integer("foreign_keys") != 1) {
      throw StoreError(file + ": this SQLite cannot enforce foreign keys");
    }
  } catch (...) {
    sqlite3_close_v2(db);
    db = nullptr;
    throw;
  }
}

// Switching a file to WAL takes an exclusive lock, and SQLite answers "database is locked"
// at once rather than waiting on busy_timeout when another connection holds the file (two
// processes opening a new store together), so the wait is here.
void Connection::enter_wal_mode() {
  const auto give_up =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(kBusyTimeout_ms);
  for (;;) {
    sqlite3_stmt* statement = nullptr;
    int rc = sqlite3_prepare_v2(db, "PRAGMA journal_mode = WAL", -1, &statement, nullptr);
    std::string mode;
    if (rc == SQLITE_OK) {
      rc = sqlite3_step(statement);
      if (rc == SQLITE_ROW) {
        mode = reinterpret_cast<const char*>(sqlite3_column_text(statement, 0));
        rc = SQLITE_OK;
      }
    }
    sqlite3_finalize(statement);
    if (rc == SQLITE_OK && mode == "wal") return;
    if (rc == SQLITE_OK) {
      throw StoreError(path + ": cannot switch to WAL mode (the journal mode stays \"" + mode +
                       "\"); the store needs a file on a local disk");
    }
    if ((rc & 0xff) != SQLITE_BUSY || std::chrono::steady_clock::now() > give_up) {
      throw StoreError(path + ": switching to WAL mode: " + sqlite3_errmsg(db));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

// results_view holds no data and is made from the field list (results/fields.hpp): a file
// whose view was made from another list (an older build) gets this build's. Under the
// write lock, so that two processes opening the file at once remake it once.
void Connection::remake_results_view_if_stale() {
  const std::string wanted = fields::results_view_sql();
  const auto stored = [&] {
    Statement view(
        db, "SELECT sql FROM sqlite_master WHERE type = 'view' AND name = 'results_view'", path);
    return view.step() ? view.text(0) + ";\n" : std::string();
  };
  if (stored() == wanted) return;
  Transaction transaction(db, path, Transaction::write);
  if (stored() == wanted) return;
  exec(schema::results_view_from_field_list(), "remaking results_view from the field list");
  transaction.commit();
}

// Each missing step in its own transaction, re-reading the version under the write lock
// so that two processes opening an old file at once apply every step exactly once. Steps
// run with foreign_keys off (it cannot change inside a transaction, and SQLite's recipe
// for rebuilding a table needs it off) and are checked with foreign_key_check before
// they commit.
void Connection::migrate() {
  for (const schema::Migration& step : schema::migrations()) {
    if (pragma_integer("user_version") >= step.version) continue;
    Transaction transaction(db, path, Transaction::write);
    const std::int64_t version = pragma_integer("user_version");
    if (version >= step.version) continue;
    if (version != step.version - 1) {
      throw StoreError(path + ": schema version " + std::to_string(version) +
                       " cannot be migrated by step " + std::to_string(step.version));
    }
    const std::string doing = "migrating to schema version " + std::to_string(step.version) + " (" +
                              std::string(step.summary) + ")";
    exec(step.sql, doing);
    if (Statement(db, "PRAGMA foreign_key_check", path).step()) {
      throw StoreError(path + ": " + doing + " left rows that break a foreign key");
    }
    exec("PRAGMA user_version = " + std::to_string(step.version), doing);
    transaction.commit();
  }
}

// Inside a write transaction.
void Connection::requeue_expired(double now) {
  Statement(db,
            "UPDATE jobs SET status = 'queued', worker = NULL, lease_expires_unix_s = NULL, "
            "progress = 0 WHERE status = 'running' AND lease_expires_unix_s < ?1",
            path)
      .bind(1, now)
      .run();
}

// The job whose result a job with this identity can reuse, 0 if none: the first that
// succeeded by running (never a reused one, so a chain is one link long).
std::int64_t Connection::reuse_source(const std::string& identity) {
  Statement source(db,
                   "SELECT id FROM jobs WHERE identity = ?1 AND status = 'succeeded' AND "
                   "reused = 0 ORDER BY id LIMIT 1",
                   path);
  source.bind(1, identity);
  return source.step() ? source.integer(0) : 0;
}

Store::Store(const std::string& path, Access access)
    : connection_(std::make_unique<Connection>(path, access)),
      queue_(connection_.get()),
      results_(connection_.get()),
      optimisations_(connection_.get()),
      settled_beds_(connection_.get()),
      checkpoints_(connection_.get()),
      design_maps_(connection_.get()) {}

Store::~Store() = default;

const std::string& Store::path() const {
  return connection_->path;
}

void Store::in_transaction(Access access, const std::function<void(sqlite3*)>& f) {
  std::lock_guard lock(connection_->mutex);
  Transaction transaction(connection_->db, connection_->path,
                          access == Access::read_only ? Transaction::read : Transaction::write);
  f(connection_->db);
  transaction.commit();
}

int Store::schema_version() {
  return schema::migrations().back().version;
}

}  // namespace granudamp::results
