#pragma once
// What the libFuzzer targets share (fuzz/README in docs/reliability.md "Fuzzing"): the
// input as text, and the one outcome a reader may have besides success. A reader
// refuses bad input with granudamp::Error (a field and what would be accepted); any
// other exception escapes LLVMFuzzerTestOneInput, and libFuzzer reports it as a crash,
// as it does a sanitizer's report, a stack overflow or a hang.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "engine/error.hpp"

namespace granudamp::fuzz {

inline std::string_view text_of(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Runs `read`; a granudamp::Error is a refusal, the expected answer to most inputs.
template <class Read>
void refused_or_read(Read read) {
  try {
    read();
  } catch (const Error& refusal) {
    if (refusal.what()[0] == '\0') __builtin_trap();  // a refusal says what is wrong
  }
}

}  // namespace granudamp::fuzz
