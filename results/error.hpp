#pragma once
// The results layer's one error type. Its message names the database file (or the blob)
// and says what was wrong and what would be accepted, e.g. "runs.sqlite: schema version 7
// is newer than this granudamp understands (2); open it with a newer granudamp or choose
// another --db file".
#include <stdexcept>
#include <string>

namespace granudamp::results {

// The faults a caller answers differently: a full disk passes (retry when there is room,
// a server says 507), a damaged file does not (restore it), a file that cannot be written
// (a read-only file, directory or mount) passes once it can be (a server says 503);
// `other` is everything else.
enum class StoreFault { other, disk_full, damaged, read_only };

class StoreError : public std::runtime_error {
 public:
  explicit StoreError(const std::string& message, StoreFault fault = StoreFault::other)
      : std::runtime_error(message), fault_(fault) {}
  StoreFault fault() const { return fault_; }

 private:
  StoreFault fault_;
};

}  // namespace granudamp::results
