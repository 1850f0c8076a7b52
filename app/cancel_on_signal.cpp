#include "cancel_on_signal.hpp"

#include <csignal>

namespace granudamp::cli {
namespace {

// Lock-free atomics are the only state a signal handler may touch.
std::atomic<bool> cancel_requested{false};
std::atomic<int> cancel_signal{0};
static_assert(std::atomic<bool>::is_always_lock_free && std::atomic<int>::is_always_lock_free);

struct sigaction previous_int, previous_term;

extern "C" void raise_cancel(int signal) {
  cancel_signal.store(signal);
  cancel_requested.store(true);
}

}  // namespace

CancelOnSignal::CancelOnSignal() {
  struct sigaction action {};
  action.sa_handler = raise_cancel;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;  // the second signal is not caught
  sigaction(SIGINT, &action, &previous_int);
  sigaction(SIGTERM, &action, &previous_term);
}

CancelOnSignal::~CancelOnSignal() {
  sigaction(SIGINT, &previous_int, nullptr);
  sigaction(SIGTERM, &previous_term, nullptr);
}

const std::atomic<bool>* CancelOnSignal::flag() const {
  return &cancel_requested;
}

int CancelOnSignal::signal_received() {
  return cancel_signal.load();
}

}  // namespace granudamp::cli
