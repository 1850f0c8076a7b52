#include "server/idempotency_keys.hpp"

#include <sqlite3.h>

#include <chrono>
#include <memory>
#include <string_view>

#include "results/error.hpp"

namespace granudamp::server {

namespace {

// The few SQLite calls this table needs, each failure a StoreError naming the file (the
// store's own wrapper is internal to results/, and two statements do not call for a
// second one).
class Query {
 public:
  Query(sqlite3* db, const std::string& path, std::string_view sql) : db_(db), path_(path) {
    sqlite3_stmt* statement = nullptr;
    check(sqlite3_prepare_v2(db, sql.data(), static_cast<int>(sql.size()), &statement, nullptr));
    statement_.reset(statement);
  }
  Query& text(int at, const std::string& value) {
    check(sqlite3_bind_text64(statement_.get(), at, value.data(), value.size(), SQLITE_TRANSIENT,
                              SQLITE_UTF8));
    return *this;
  }
  Query& text_or_null(int at, const std::string& value) {
    if (!value.empty()) return text(at, value);
    check(sqlite3_bind_null(statement_.get(), at));
    return *this;
  }
  Query& integer(int at, int value) {
    check(sqlite3_bind_int(statement_.get(), at, value));
    return *this;
  }
  Query& real(int at, double value) {
    check(sqlite3_bind_double(statement_.get(), at, value));
    return *this;
  }
  // True with a row to read, false when done.
  bool step() {
    const int rc = sqlite3_step(statement_.get());
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) check(rc);
    return false;
  }
  std::string column_text(int column) const {
    const auto* bytes = sqlite3_column_text(statement_.get(), column);
    return bytes ? std::string(
                       reinterpret_cast<const char*>(bytes),
                       static_cast<std::size_t>(sqlite3_column_bytes(statement_.get(), column)))
                 : std::string();
  }
  int column_integer(int column) const { return sqlite3_column_int(statement_.get(), column); }

 private:
  void check(int rc) const {
    if (rc != SQLITE_OK) {
      throw results::StoreError(path_ + ": the idempotency keys: " + sqlite3_errmsg(db_));
    }
  }
  struct Finalize {
    void operator()(sqlite3_stmt* statement) const { sqlite3_finalize(statement); }
  };
  sqlite3* db_;
  const std::string& path_;
  std::unique_ptr<sqlite3_stmt, Finalize> statement_;
};

std::optional<StoredAnswer> read_answer(sqlite3* db, const std::string& path,
                                        const std::string& scope, const std::string& key) {
  Query answer(db, path,
               "SELECT request_hash, status, body, location FROM idempotency_keys "
               "WHERE scope = ?1 AND key = ?2");
  answer.text(1, scope).text(2, key);
  if (!answer.step()) return std::nullopt;
  return StoredAnswer{answer.column_text(0), answer.column_integer(1), answer.column_text(2),
                      answer.column_text(3)};
}

}  // namespace

std::optional<StoredAnswer> stored_answer(results::Store& store, const std::string& scope,
                                          const std::string& key) {
  std::optional<StoredAnswer> found;
  store.in_transaction([&](sqlite3* db) { found = read_answer(db, store.path(), scope, key); });
  return found;
}

StoredAnswer store_answer(results::Store& store, const std::string& scope, const std::string& key,
                          const StoredAnswer& answer) {
  const double now_unix_s =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  StoredAnswer kept = answer;
  store.in_transaction([&](sqlite3* db) {
    Query(db, store.path(),
          "INSERT OR IGNORE INTO idempotency_keys (key, scope, request_hash, status, body, "
          "location, created_unix_s) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)")
        .text(1, key)
        .text(2, scope)
        .text(3, answer.request_hash)
        .integer(4, answer.status)
        .text(5, answer.body)
        .text_or_null(6, answer.location)
        .real(7, now_unix_s)
        .step();
    kept = read_answer(db, store.path(), scope, key).value_or(answer);
  });
  return kept;
}

}  // namespace granudamp::server
