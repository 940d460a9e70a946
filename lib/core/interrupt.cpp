#include "core/interrupt.h"

#include <atomic>

namespace hv {
namespace {

// Lock-free, so the handler may touch it (async-signal-safe).
std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

extern "C" void on_interrupt(int signal_number) {
  g_signal.store(signal_number);
  // The next one terminates as usual (signal() is async-signal-safe).
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

}  // namespace

ExitCode exit_code_for_signal(int signal_number) {
  return static_cast<ExitCode>(128 + signal_number);
}

int interrupt_signal() {
  return g_signal.load();
}

void reset_interrupt() {
  g_signal.store(0);
}

InterruptGuard::InterruptGuard() {
  struct sigaction action {};
  action.sa_handler = on_interrupt;
  sigemptyset(&action.sa_mask);
  // Reads in flight carry on (no EINTR surfacing as a failed frame); the loop checks the flag
  // between frames.
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, &previous_int_);
  sigaction(SIGTERM, &action, &previous_term_);
}

InterruptGuard::~InterruptGuard() {
  sigaction(SIGINT, &previous_int_, nullptr);
  sigaction(SIGTERM, &previous_term_, nullptr);
}

}  // namespace hv
