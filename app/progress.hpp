#pragma once
// Run progress on stderr, from RunOptions::on_progress: on a terminal one line that
// updates in place; otherwise (a log file, a pipe) a line every few seconds and at each
// new phase.
#include <chrono>
#include <cstdio>
#include <string>

#include "engine/simulate.hpp"

namespace granudamp::cli {

class ProgressReporter {
 public:
  explicit ProgressReporter(std::FILE* stream);
  ~ProgressReporter();  // ends the updating line
  ProgressReporter(const ProgressReporter&) = delete;
  ProgressReporter& operator=(const ProgressReporter&) = delete;

  void report(const Progress& progress);

 private:
  std::FILE* stream_;
  bool terminal_;
  bool line_open_ = false;
  std::string last_phase_;
  std::chrono::steady_clock::time_point last_line_{};
};

// "2h05m", "3m07s", "12s"; "?" for a negative or non-finite estimate.
std::string format_duration(double seconds);

}  // namespace granudamp::cli
