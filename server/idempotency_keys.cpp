#include "server/idempotency_keys.hpp"

#include <sqlite3.h>

#include <chrono>

#include "results/statement.hpp"

namespace granudamp::server {

namespace {

std::optional<StoredAnswer> read_answer(sqlite3* db, const std::string& path,
                                        const std::string& scope, const std::string& key) {
  results::Statement answer(db,
                            "SELECT request_hash, status, body, location FROM idempotency_keys "
                            "WHERE scope = ?1 AND key = ?2",
                            path);
  answer.bind(1, scope).bind(2, key);
  if (!answer.step()) return std::nullopt;
  return StoredAnswer{answer.text(0), static_cast<int>(answer.integer(1)), answer.text(2),
                      answer.text(3)};
}

}  // namespace

std::optional<StoredAnswer> stored_answer(results::Store& store, const std::string& scope,
                                          const std::string& key) {
  std::optional<StoredAnswer> found;
  store.in_transaction(results::Store::Access::read_only,
                       [&](sqlite3* db) { found = read_answer(db, store.path(), scope, key); });
  return found;
}

StoredAnswer store_answer(results::Store& store, const std::string& scope, const std::string& key,
                          const StoredAnswer& answer) {
  const double now_unix_s =
      std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  StoredAnswer kept = answer;
  store.in_transaction(results::Store::Access::read_write, [&](sqlite3* db) {
    results::Statement(db,
                       "INSERT OR IGNORE INTO idempotency_keys (key, scope, request_hash, "
                       "status, body, location, created_unix_s) "
                       "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
                       store.path())
        .bind(1, key)
        .bind(2, scope)
        .bind(3, answer.request_hash)
        .bind(4, answer.status)
        .bind(5, answer.body)
        .bind_text_or_null(6, answer.location)
        .bind(7, now_unix_s)
        .run();
    kept = read_answer(db, store.path(), scope, key).value_or(answer);
  });
  return kept;
}

}  // namespace granudamp::server
