#pragma once
// The results layer's one error type. Its message names the database file (or the blob)
// and says what was wrong and what would be accepted, e.g. "runs.sqlite: schema version 7
// is newer than this granudamp understands (2); open it with a newer granudamp or choose
// another --db file".
#include <stdexcept>
#include <string>

namespace granudamp::results {

class StoreError : public std::runtime_error {
 public:
  explicit StoreError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace granudamp::results
