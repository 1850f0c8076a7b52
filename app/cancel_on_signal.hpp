#pragma once
// Ctrl-C and SIGTERM as a cancel request: while a CancelOnSignal lives, SIGINT and SIGTERM
// (and the signals it is given) raise its flag (RunOptions::cancel), so the engine stops
// at its next check and the run ends cleanly. A second signal gets the default action:
// the process ends at once.
#include <atomic>
#include <csignal>
#include <initializer_list>
#include <utility>
#include <vector>

namespace granudamp::cli {

class CancelOnSignal {
 public:
  // Installs the handlers: SIGINT, SIGTERM and `more` (a Slurm task's warning signal,
  // SIGUSR1, for granudamp worker).
  explicit CancelOnSignal(std::initializer_list<int> more = {});
  ~CancelOnSignal();  // restores the previous ones
  CancelOnSignal(const CancelOnSignal&) = delete;
  CancelOnSignal& operator=(const CancelOnSignal&) = delete;

  const std::atomic<bool>* flag() const;
  // The signal that raised the flag, or 0.
  static int signal_received();

 private:
  std::vector<std::pair<int, struct sigaction>> previous_;
};

}  // namespace granudamp::cli
