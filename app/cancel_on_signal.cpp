#include "cancel_on_signal.hpp"

#include <csignal>
#include <utility>

namespace granudamp::cli {
namespace {

// Lock-free atomics are the only state a signal handler may touch.
std::atomic<bool> cancel_requested{false};
std::atomic<int> cancel_signal{0};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free);

extern "C" void raise_cancel(int signal) {
  cancel_signal.store(signal);
  cancel_requested.store(true);
}

}  // namespace

CancelOnSignal::CancelOnSignal(std::initializer_list<int> more) {
  struct sigaction action {};
  action.sa_handler = raise_cancel;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;  // the second signal is not caught
  std::vector<int> signals = {SIGINT, SIGTERM};
  signals.insert(signals.end(), more.begin(), more.end());
  for (const int signal : signals) {
    struct sigaction previous {};
    sigaction(signal, &action, &previous);
    previous_.emplace_back(signal, previous);
  }
}

CancelOnSignal::~CancelOnSignal() {
  for (const auto& [signal, previous] : previous_) sigaction(signal, &previous, nullptr);
}

const std::atomic<bool>* CancelOnSignal::flag() const {
  return &cancel_requested;
}

int CancelOnSignal::signal_received() {
  return cancel_signal.load();
}

}  // namespace granudamp::cli
