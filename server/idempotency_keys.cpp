#include "server/idempotency_keys.hpp"

#include <sqlite3.h>

#include <chrono>

#include "results/statement.hpp"

namespace granudamp::server {

namespace {

// HTTP's "102 Processing": within the table's CHECK (status BETWEEN 100 AND 599), and never
// an answer the server gives, so it marks a claim whose request has not answered yet.
constexpr int kInProgress = 102;

double unix_now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

struct Row {
  StoredAnswer answer;
  double created_unix_s = 0;
};

std::optional<Row> read_row(sqlite3* db, const std::string& path, const std::string& scope,
                            const std::string& key) {
  results::Statement row(db,
                         "SELECT request_hash, status, body, location, created_unix_s "
                         "FROM idempotency_keys WHERE scope = ?1 AND key = ?2",
                         path);
  row.bind(1, scope).bind(2, key);
  if (!row.step()) return std::nullopt;
  return Row{{row.text(0), static_cast<int>(row.integer(1)), row.text(2), row.text(3)},
             row.real(4)};
}

void write_row(sqlite3* db, const std::string& path, const std::string& scope,
               const std::string& key, const StoredAnswer& answer) {
  results::Statement(db,
                     "INSERT OR REPLACE INTO idempotency_keys (key, scope, request_hash, "
                     "status, body, location, created_unix_s) "
                     "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                     path)
      .bind(1, key)
      .bind(2, scope)
      .bind(3, answer.request_hash)
      .bind(4, answer.status)
      .bind(5, answer.body)
      .bind_text_or_null(6, answer.location)
      .bind(7, unix_now_s())
      .run();
}

}  // namespace

KeyClaim claim_key(results::Store& store, const std::string& scope, const std::string& key,
                   const std::string& request_hash, double abandoned_after_s) {
  KeyClaim claim;
  store.in_transaction(results::Store::Access::read_write, [&](sqlite3* db) {
    const std::optional<Row> row = read_row(db, store.path(), scope, key);
    const bool abandoned = row && row->answer.status == kInProgress &&
                           row->created_unix_s < unix_now_s() - abandoned_after_s;
    if (row && !abandoned) {
      claim.state = row->answer.status == kInProgress ? KeyClaim::State::in_progress
                                                      : KeyClaim::State::answered;
      claim.answer = row->answer;
      return;
    }
    claim.state = KeyClaim::State::mine;
    write_row(db, store.path(), scope, key, {request_hash, kInProgress, "", ""});
  });
  return claim;
}

void finish_key(results::Store& store, const std::string& scope, const std::string& key,
                const StoredAnswer& answer) {
  store.in_transaction(results::Store::Access::read_write,
                       [&](sqlite3* db) { write_row(db, store.path(), scope, key, answer); });
}

void release_key(results::Store& store, const std::string& scope, const std::string& key) {
  store.in_transaction(results::Store::Access::read_write, [&](sqlite3* db) {
    results::Statement(db,
                       "DELETE FROM idempotency_keys WHERE scope = ?1 AND key = ?2 AND "
                       "status = ?3",
                       store.path())
        .bind(1, scope)
        .bind(2, key)
        .bind(3, kInProgress)
        .run();
  });
}

}  // namespace granudamp::server
