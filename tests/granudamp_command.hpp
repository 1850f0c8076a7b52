#pragma once
// The tests that drive the granudamp executable: one command run to its end with its
// stdout and stderr, a file's whole text, and the quick example scene.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "process.hpp"

namespace granudamp::testing {

// examples/scenes/quick.json: the scene that runs in well under a second.
inline const std::filesystem::path kQuick =
    std::filesystem::path(GRANUDAMP_SOURCE_DIR) / "examples" / "scenes" / "quick.json";

// The whole text of `file`; "" if it cannot be read.
inline std::string read_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

struct Finished {
  int exit_code = -1;  // as Process::wait gives it (-1: killed at the timeout)
  std::string out, err;
};

// Runs `granudamp ARGS...` to its end (at most `timeout`), its output in `dir`/out and err.
inline Finished run_granudamp(const std::vector<std::string>& args,
                              const std::filesystem::path& dir, std::chrono::seconds timeout) {
  Process p(args, dir / "out", dir / "err");
  Finished f;
  f.exit_code = p.wait(timeout);
  f.out = read_text(dir / "out");
  f.err = read_text(dir / "err");
  return f;
}

}  // namespace granudamp::testing
