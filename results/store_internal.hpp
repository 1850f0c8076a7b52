#pragma once
// The pieces of the store that its implementation files share (store.cpp and the files
// of its parts: store_queue.cpp, store_results.cpp, ...): the transaction wrapper and the
// connection (the prepared-statement wrapper is results/statement.hpp). Not for use
// outside results/.
#include <sqlite3.h>

#include <charconv>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>

#include "results/integrity.hpp"
#include "results/statement.hpp"
#include "results/store.hpp"

namespace granudamp::results::internal {

// How long a call waits for another connection's write lock before giving up. Writes are
// single short transactions, so a wait this long means something is stuck.
inline constexpr int kBusyTimeout_ms = 10'000;
inline constexpr std::size_t kSeriesColumns = 6;  // t, z1, z2, floor, ceiling, wall force

inline double now_unix_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

inline const char* const kStatusNames[] = {"queued", "running", "succeeded", "failed", "cancelled"};

inline JobStatus status_from(const std::string& text, const std::string& where,
                             const char* what = "a job") {
  if (const std::optional<JobStatus> status = parse_job_status(text)) return *status;
  throw StoreError(where + ": " + what + " has the unknown status \"" + text + "\"");
}

// The columns job_record reads, in its order.
inline constexpr std::string_view kJobColumns =
    "id, sweep_id, job_index, repeat, identity, scene_json, settle_key, status, attempts, "
    "progress, reused, reused_from, error, worker, lease_expires_unix_s, queued_unix_s, "
    "started_unix_s, finished_unix_s";

inline JobRecord job_record(const Statement& row, const std::string& where) {
  JobRecord job;
  job.job_id = row.integer(0);
  job.sweep_id = row.integer(1);
  job.index = static_cast<int>(row.integer(2));
  job.repeat = static_cast<int>(row.integer(3));
  job.identity = row.text(4);
  job.scene_json = row.text(5);
  job.settle_key = row.text(6);
  job.status = status_from(row.text(7), where);
  job.attempts = static_cast<int>(row.integer(8));
  job.progress = row.real(9);
  job.reused = row.integer(10) != 0;
  job.reused_from = row.integer(11);
  job.error = row.text(12);
  job.worker = row.text(13);
  job.lease_expires_unix_s = row.real(14);
  job.queued_unix_s = row.real(15);
  job.started_unix_s = row.real(16);
  job.finished_unix_s = row.real(17);
  return job;
}

inline void exec(sqlite3* db, std::string_view sql, const std::string& where,
                 const std::string& doing) {
  char* message = nullptr;
  if (const int rc = sqlite3_exec(db, std::string(sql).c_str(), nullptr, nullptr, &message);
      rc != SQLITE_OK) {
    const std::string text = message ? message : sqlite3_errmsg(db);
    sqlite3_free(message);
    throw StoreError(where + ": " + doing + ": " + text, fault_of(rc));
  }
}

// A transaction that rolls back unless committed. Writers take the write lock at BEGIN
// (IMMEDIATE), so they queue on busy_timeout instead of failing when a read would have to
// become a write under another writer.
// Writers of one file in this process take turns here before SQLite's write lock:
// waiting on a mutex is first come, first served, where SQLite's busy wait lets a
// late writer win and an early one sleep again (seconds, under a few dozen writers).
inline std::mutex& writer_turn(const std::string& path) {
  static std::mutex registry_mutex;
  static std::map<std::string, std::unique_ptr<std::mutex>> turns;
  const std::lock_guard lock(registry_mutex);
  std::unique_ptr<std::mutex>& turn = turns[path];
  if (!turn) turn = std::make_unique<std::mutex>();
  return *turn;
}

class Transaction {
 public:
  enum Kind { read, write };
  Transaction(sqlite3* db, const std::string& where, Kind kind) : db_(db), where_(where) {
    if (kind == write) turn_ = std::unique_lock(writer_turn(where_));
    exec(db_, kind == write ? "BEGIN IMMEDIATE" : "BEGIN", where_, "starting a transaction");
  }
  ~Transaction() {
    if (!done_) sqlite3_exec(db_, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  void commit() {
    exec(db_, "COMMIT", where_, "committing");
    done_ = true;
  }

 private:
  sqlite3* db_;
  const std::string& where_;
  std::unique_lock<std::mutex> turn_;
  bool done_ = false;
};

}  // namespace granudamp::results::internal

namespace granudamp::results {

// A job's output checked before a write (no NaN scalar: StoreError), and written into
// results, result_scalars and series inside the caller's transaction; queued jobs with
// `identity` become reused from `job_id` (finish_job and import_result).
namespace internal {
void check_output(const std::string& path, std::int64_t job_id, const JobOutput& output);
void insert_output(sqlite3* db, const std::string& path, std::int64_t job_id,
                   const std::string& identity, const JobOutput& output,
                   const std::string& series_blob, double now);
}  // namespace internal

namespace internal {

// The open file: what every part of a Store works through (impl_ in each part).
struct Connection {
  std::string path;
  sqlite3* db = nullptr;
  std::mutex mutex;  // one call at a time on this connection

  Connection(const std::string& file, Store::Access access);
  ~Connection() { sqlite3_close_v2(db); }

  void exec(std::string_view sql, const std::string& doing) {
    internal::exec(db, sql, path, doing);
  }
  std::int64_t pragma_integer(const char* pragma) {
    Statement statement(db, std::string("PRAGMA ") + pragma, path);
    return statement.step() ? statement.integer(0) : 0;
  }
  void enter_wal_mode();
  void migrate();
  void remake_results_view_if_stale();
  void requeue_expired(double now);
  std::int64_t reuse_source(const std::string& identity);
};

}  // namespace internal

}  // namespace granudamp::results
