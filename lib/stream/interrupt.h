// SIGINT/SIGTERM for batch runs: the handler only records the signal, so that the frame being
// written is finished (its temporary file renamed into place) and the loop stops before the
// next frame. A second signal of the same kind gets the default action, so an impatient user
// can still kill the program at once.
#pragma once

namespace hv {

// Installs the handlers for SIGINT and SIGTERM (idempotent).
void install_interrupt_handlers();

// The signal number received since the handlers were installed (or reset), 0 if none.
int interrupt_signal();
inline bool interrupt_requested() {
  return interrupt_signal() != 0;
}

// Puts back the default actions (the end of a batch run, or a test).
void remove_interrupt_handlers();

// Forgets a received signal (for tests).
void reset_interrupt();

}  // namespace hv
