#pragma once
// How long a test waits for something that must happen before it calls it a stall: a
// guard, never a speed figure. Under -fsanitize=address (scripts/test.sh --sanitize) the
// engine runs about ten times slower (tests/CMakeLists.txt, HardCases: 24-68 s in a Release
// build, up to 600 s there), so a guard sized for a Release build waits ten times longer
// there, as ctest's per-test limit does.
#include <chrono>

namespace granudamp::testing {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr int kStallGuardScale = 10;
#else
inline constexpr int kStallGuardScale = 1;
#endif

template <class Rep, class Period>
constexpr std::chrono::duration<Rep, Period> stall_guard(std::chrono::duration<Rep, Period> release) {
  return release * kStallGuardScale;
}

}  // namespace granudamp::testing
