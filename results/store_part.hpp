#pragma once
// What every part of a Store (job_queue.hpp, job_results.hpp, optimisations.hpp,
// settled_beds.hpp) holds: the open file's connection. Parts are made by their Store and
// live as long as it; they are not copied.
namespace granudamp::results {

class Store;

namespace internal {

struct Connection;

class StorePart {
 public:
  StorePart(const StorePart&) = delete;
  StorePart& operator=(const StorePart&) = delete;

 protected:
  explicit StorePart(Connection* connection) : impl_(connection) {}
  ~StorePart() = default;
  Connection* impl_;
};

}  // namespace internal
}  // namespace granudamp::results
