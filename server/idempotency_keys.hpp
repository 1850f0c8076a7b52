#pragma once
// Answers to POST requests that carried an Idempotency-Key (docs/api.md): a repeat of the
// request with the same key gets the stored answer; the same key with another request is
// refused (its request_hash differs). A key is claimed before its request runs, in one
// transaction, so that of concurrent requests with one key exactly one runs. The answers
// are the server's: this file is the only code that reads or writes them, in the table
// idempotency_keys of the store's file (made by schema step 3, results/schema.cpp, as
// shipped; the store itself knows nothing of HTTP and lends its connection through
// Store::in_transaction).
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

// What claim_key found under (scope, key). scope: method and path, "POST /v1/sweeps".
struct KeyClaim {
  enum class State {
    mine,         // claimed now: run the request, then finish_key or release_key
    answered,     // `answer` is the stored answer (its request_hash may differ)
    in_progress,  // another request with this key is running; `answer.request_hash` is its
  };
  State state = State::mine;
  StoredAnswer answer;
};

// Claims (scope, key) for the request with `request_hash`: a row marked in progress (status
// 102, no body) where none is, or where one is that has been in progress longer than
// `abandoned_after_s` (its server stopped before it answered).
KeyClaim claim_key(results::Store& store, const std::string& scope, const std::string& key,
                   const std::string& request_hash, double abandoned_after_s);
// Stores the answer of the request that claimed (scope, key).
void finish_key(results::Store& store, const std::string& scope, const std::string& key,
                const StoredAnswer& answer);
// Gives a claim up, for an answer not worth keeping (5xx: a repeat may succeed).
void release_key(results::Store& store, const std::string& scope, const std::string& key);

}  // namespace granudamp::server
