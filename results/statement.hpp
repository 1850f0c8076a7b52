#pragma once
// One prepared SQLite statement, every failure a StoreError naming the file and what was
// done: what the store's parts run their SQL with, and a layer that keeps a table of its
// own in the store's file (the server's idempotency keys, through Store::in_transaction).
#include <sqlite3.h>

#include <charconv>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "results/error.hpp"
#include "results/integrity.hpp"
#include "results/records.hpp"

namespace granudamp::results {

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
  // The text without a copy, valid until the next step or reset.
  std::string_view text_view(int column) const {
    const auto* bytes = sqlite3_column_text(statement_, column);
    return bytes ? std::string_view(
                       reinterpret_cast<const char*>(bytes),
                       static_cast<std::size_t>(sqlite3_column_bytes(statement_, column)))
                 : std::string_view();
  }
  std::string blob(int column) const {
    const auto* bytes = static_cast<const char*>(sqlite3_column_blob(statement_, column));
    return bytes ? std::string(bytes,
                               static_cast<std::size_t>(sqlite3_column_bytes(statement_, column)))
                 : std::string();
  }
  // The value as SQLite holds it, typed (records.hpp Cell).
  Cell cell(int column) const {
    switch (sqlite3_column_type(statement_, column)) {
      case SQLITE_NULL:
        return std::monostate{};
      case SQLITE_INTEGER:
        return integer(column);
      case SQLITE_FLOAT:
        return real(column);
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
                     internal::fault_of(sqlite3_extended_errcode(db_)));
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

}  // namespace granudamp::results
