// SIGINT/SIGTERM for batch runs: the handler only records the signal, so that the frame being
// written is finished (its temporary file renamed into place) and the loop stops before the
// next frame. A second signal of the same kind gets the default action, so an impatient user
// can still end the program at once.
#pragma once

#include <csignal>

namespace hv {

// The signal number received since the last reset, 0 if none.
int interrupt_signal();
inline bool interrupt_requested() {
  return interrupt_signal() != 0;
}

// Forgets a received signal.
void reset_interrupt();

// While it lives, SIGINT and SIGTERM are recorded instead of ending the process; the previous
// actions (the default, or a test framework's) come back when it is destroyed. Not nestable
// across threads; one per batch run.
class InterruptGuard {
 public:
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;

 private:
  struct sigaction previous_int_ {};
  struct sigaction previous_term_ {};
};

}  // namespace hv
