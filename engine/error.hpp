#pragma once
// The engine's one error type. Input errors carry the JSON pointer of the offending
// scene field (e.g. "/granules/mass_kg"); simulation errors leave it empty and say in
// the message when (time, step), where (particle) and the likely cause.
#include <cstdio>
#include <stdexcept>
#include <string>

namespace granudamp {

class Error : public std::runtime_error {
 public:
  Error(std::string pointer, const std::string& message)
      : std::runtime_error(pointer.empty() ? message : pointer + ": " + message),
        pointer_(std::move(pointer)),
        message_(message) {}
  const std::string& pointer() const { return pointer_; }
  // What is wrong, without the pointer in front.
  const std::string& message() const { return message_; }

 private:
  std::string pointer_;
  std::string message_;
};

// A number as a message shows it: shortest %g form, e.g. 2e-07, 0.3, 18000.
inline std::string number_text(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

}  // namespace granudamp
