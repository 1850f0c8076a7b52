#pragma once
// What detects a damaged store (internal to results/; docs/reliability.md "Faults"):
// SQLite's own structural check when a file is opened, and a SHA-256 over every stored
// result and series (schema version 7), checked whenever one is read, so that a flipped
// byte is reported instead of served.
#include <sqlite3.h>

#include <cstdint>
#include <string>
#include <string_view>

#include "results/error.hpp"

namespace granudamp::results::internal {

// The fault a failed SQLite call stands for (its result code, extended or not).
StoreFault fault_of(int sqlite_result_code);

// Makes granudamp_sha256(X), the hex SHA-256 of a text or blob, callable on `db`: the
// checksum columns are written with it, and migration 7 fills them with it.
void register_checksum_function(sqlite3* db);

// PRAGMA quick_check on the file, once per file per process (it reads every page):
// StoreError(damaged) naming the file and what SQLite found.
void check_structure_once(sqlite3* db, const std::string& path);

// StoreError(damaged) unless `stored_sha256` is the SHA-256 of `bytes`, job `job_id`'s
// `what` ("result", "series") as read.
void check_checksum(const std::string& path, std::int64_t job_id, const char* what,
                    std::string_view bytes, std::string_view stored_sha256);

}  // namespace granudamp::results::internal
