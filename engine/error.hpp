#pragma once
// The engine's one error type. Input errors carry the JSON pointer of the offending
// scene field (e.g. "/granules/mass_kg"); simulation errors leave it empty and say in
// the message when (time, step), where (particle) and the likely cause.
#include <stdexcept>
#include <string>

namespace granudamp {

class Error : public std::runtime_error {
 public:
  Error(std::string pointer, const std::string& message)
      : std::runtime_error(pointer.empty() ? message : pointer + ": " + message),
        pointer_(std::move(pointer)) {}
  const std::string& pointer() const { return pointer_; }

 private:
  std::string pointer_;
};

}  // namespace granudamp
