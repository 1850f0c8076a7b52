#pragma once
// Ctrl-C and SIGTERM as a cancel request: while a CancelOnSignal lives, SIGINT and SIGTERM
// raise its flag (RunOptions::cancel), so the engine stops at its next check and the run
// ends cleanly. A second signal gets the default action: the process ends at once.
#include <atomic>

namespace granudamp::cli {

class CancelOnSignal {
 public:
  CancelOnSignal();   // installs the handlers
  ~CancelOnSignal();  // restores the previous ones
  CancelOnSignal(const CancelOnSignal&) = delete;
  CancelOnSignal& operator=(const CancelOnSignal&) = delete;

  const std::atomic<bool>* flag() const;
  // The signal that raised the flag, or 0.
  static int signal_received();
};

}  // namespace granudamp::cli
