#include "stream/interrupt.h"

#include <atomic>
#include <csignal>

namespace hv {
namespace {

// Lock-free, so the handler may touch it (async-signal-safe).
std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

extern "C" void on_interrupt(int signal_number) {
  g_signal.store(signal_number);
  // The next one of the same kind terminates as usual.
  std::signal(signal_number, SIG_DFL);
}

void arm() {
  struct sigaction action {};
  action.sa_handler = on_interrupt;
  sigemptyset(&action.sa_mask);
  // Reads in flight carry on (no EINTR surfacing as a failed frame); the loop checks the flag
  // between frames.
  action.sa_flags = SA_RESTART;
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

}  // namespace

void install_interrupt_handlers() {
  arm();
}

int interrupt_signal() {
  return g_signal.load();
}

void remove_interrupt_handlers() {
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

void reset_interrupt() {
  g_signal.store(0);
}

}  // namespace hv
