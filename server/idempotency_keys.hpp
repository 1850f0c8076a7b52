#pragma once
// Answers to POST requests that carried an Idempotency-Key (docs/api.md): a repeat of the
// request with the same key gets the stored answer; the same key with another request is
// refused (its request_hash differs). The answers are the server's: this file is the only
// code that reads or writes them, in the table idempotency_keys of the store's file (made
// by schema step 3, results/schema.cpp, as shipped; the store itself knows nothing of
// HTTP and lends its connection through Store::in_transaction).
#include <optional>
#include <string>

#include "results/store.hpp"

namespace granudamp::server {

// The answer given to a POST that carried an Idempotency-Key.
struct StoredAnswer {
  std::string request_hash;  // sha256_hex of the request body it answered
  int status = 0;
  std::string body;
  std::string location;  // "" if none
};

// The answer stored under (scope, key), if any. scope: method and path, "POST /v1/sweeps".
std::optional<StoredAnswer> stored_answer(results::Store& store, const std::string& scope,
                                          const std::string& key);

// Stores `answer` under (scope, key) unless an answer is there already; returns the one
// that is stored afterwards (the first, if two requests raced).
StoredAnswer store_answer(results::Store& store, const std::string& scope, const std::string& key,
                          const StoredAnswer& answer);

}  // namespace granudamp::server
