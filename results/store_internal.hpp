#pragma once
// The pieces of the store that its implementation files share (store.cpp and the files
// of its parts: store_queue.cpp, store_results.cpp, ...): the prepared-statement and
// transaction wrappers and the connection. Not for use outside results/.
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
#include "results/store.hpp"

namespace granudamp::results::internal {

// How long a call waits for another connection's write lock before giving up. Writes are
// single short transactions, so a wait this long means something is stuck.
inline constexpr int kBusyTimeout_ms = 10'000;
inline constexpr std::size_t kSeriesColumns = 6;  // t, z1, z2, floor, ceiling, wall force

inline double now_unix_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// The shortest text that reads back to the same double.
inline std::string round_trip_text(double value) {
  char buffer[32];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, ec == std::errc() ? end : buffer);
}

// One prepared statement; every failure a StoreError naming the file and what was done.
class Statement {
 public:
  Statement(sqlite3* db, std::string_view sql, const std::string& where) : db_(db), where_(where) {
    if (sqlite3_prepare_v2(db, sql.data(), static_cast<int>(sql.size()), &statement_, nullptr) !=
        SQLITE_OK) {
      fail("preparing");
    }
  }
  ~Statement() { sqlite3_finalize(statement_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int at, double value) {
    return check(sqlite3_bind_double(statement_, at, value));
  }
  Statement& bind(int at, std::int64_t value) {
    return check(sqlite3_bind_int64(statement_, at, value));
  }
  Statement& bind(int at, int value) { return check(sqlite3_bind_int(statement_, at, value)); }
  Statement& bind(int at, std::string_view text) {
    return check(sqlite3_bind_text64(statement_, at, text.data(), text.size(), SQLITE_TRANSIENT,
                                     SQLITE_UTF8));
  }
  Statement& bind(int at, const char* text) { return bind(at, std::string_view(text)); }
  Statement& bind(int at, const std::string& text) { return bind(at, std::string_view(text)); }
  Statement& bind_blob(int at, std::string_view bytes) {
    return check(sqlite3_bind_blob64(statement_, at, bytes.data(), bytes.size(), SQLITE_TRANSIENT));
  }
  Statement& bind_null(int at) { return check(sqlite3_bind_null(statement_, at)); }
  // "" as NULL: for the optional text columns.
  Statement& bind_text_or_null(int at, std::string_view text) {
    return text.empty() ? bind_null(at) : bind(at, text);
  }

  // True with a row to read, false when done.
  bool step() {
    const int rc = sqlite3_step(statement_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    fail("running");
  }
  // Runs a statement that returns no rows.
  void run() {
    while (step()) {
    }
  }
  void reset() {
    sqlite3_reset(statement_);
    sqlite3_clear_bindings(statement_);
  }

  int columns() const { return sqlite3_column_count(statement_); }
  std::string name(int column) const { return sqlite3_column_name(statement_, column); }
  bool null(int column) const { return sqlite3_column_type(statement_, column) == SQLITE_NULL; }
  std::int64_t integer(int column) const { return sqlite3_column_int64(statement_, column); }
  double real(int column) const { return sqlite3_column_double(statement_, column); }
  std::string text(int column) const {
    const auto* bytes = sqlite3_column_text(statement_, column);
    return bytes ? std::string(reinterpret_cast<const char*>(bytes),
                               static_cast<std::size_t>(sqlite3_column_bytes(statement_, column)))
                 : std::string();
  }
  std::string blob(int column) const {
    const auto* bytes = static_cast<const char*>(sqlite3_column_blob(statement_, column));
    return bytes ? std::string(bytes,
                               static_cast<std::size_t>(sqlite3_column_bytes(statement_, column)))
                 : std::string();
  }
  // The value as results_table shows it: NULL as nullopt, numbers in shortest form.
  std::optional<std::string> display(int column) const {
    switch (sqlite3_column_type(statement_, column)) {
      case SQLITE_NULL:
        return std::nullopt;
      case SQLITE_INTEGER:
        return std::to_string(integer(column));
      case SQLITE_FLOAT:
        return round_trip_text(real(column));
      default:
        return text(column);
    }
  }

 private:
  Statement& check(int rc) {
    if (rc != SQLITE_OK) fail("binding a value for");
    return *this;
  }
  [[noreturn]] void fail(const char* doing) const {
    throw StoreError(where_ + ": " + doing + " \"" + first_line(sqlite3_sql(statement_)) +
                         "\": " + sqlite3_errmsg(db_),
                     fault_of(sqlite3_extended_errcode(db_)));
  }
  static std::string first_line(const char* sql) {
    std::string_view text = sql ? sql : "";
    while (!text.empty() && (text.front() == '\n' || text.front() == ' ')) text.remove_prefix(1);
    return std::string(text.substr(0, text.find('\n')));
  }
  sqlite3* db_;
  const std::string& where_;
  sqlite3_stmt* statement_ = nullptr;
};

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
    internal::Statement statement(db, std::string("PRAGMA ") + pragma, path);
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
