#include "progress.hpp"

#include <unistd.h>

#include <cmath>

namespace granudamp::cli {
namespace {

// Between lines when stderr is not a terminal.
constexpr std::chrono::seconds kLogInterval{5};

}  // namespace

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const long total = std::lround(seconds);
  char text[32];
  if (total >= 3600) {
    std::snprintf(text, sizeof text, "%ldh%02ldm", total / 3600, total / 60 % 60);
  } else if (total >= 60) {
    std::snprintf(text, sizeof text, "%ldm%02lds", total / 60, total % 60);
  } else {
    std::snprintf(text, sizeof text, "%lds", total);
  }
  return text;
}

ProgressReporter::ProgressReporter(std::FILE* stream)
    : stream_(stream), terminal_(isatty(fileno(stream)) == 1) {}

ProgressReporter::~ProgressReporter() {
  if (line_open_) std::fputc('\n', stream_);
}

void ProgressReporter::report(const Progress& p) {
  const auto now = std::chrono::steady_clock::now();
  const bool new_phase = p.phase != last_phase_;
  if (!terminal_ && !new_phase && now - last_line_ < kLogInterval) return;
  last_phase_ = p.phase;
  last_line_ = now;
  char line[160];
  std::snprintf(line, sizeof line, "granudamp: %s %5.1f%%, t = %.4g s, about %s left",
                last_phase_.c_str(), 100 * p.fraction, p.simulated_time_s,
                format_duration(p.eta_s).c_str());
  if (terminal_) {
    std::fprintf(stream_, "\r%s\033[K", line);  // \033[K clears what a longer line left
    line_open_ = true;
  } else {
    std::fprintf(stream_, "%s\n", line);
  }
  std::fflush(stream_);
}

}  // namespace granudamp::cli
