// SIGINT/SIGTERM for batch runs (hv-render's frame loop, hv-preprocess): the handler only
// records the signal, so that the work in flight is finished (a frame or a step chunk renamed
// into place) and the run stops before the next piece, removes its own temporary files and
// exits 130 (SIGINT) or 143 (SIGTERM), as a shell reports a process its signal ended. After the
// first signal both go back to their default action, so a second one (of either kind) ends the
// program at once.
#pragma once

#include <csignal>

#include "core/error.h"

namespace hv {

// 130 for SIGINT, 143 for SIGTERM (128 + the signal number, the shell's convention).
ExitCode exit_code_for_signal(int signal_number);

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
