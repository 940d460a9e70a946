// SIGINT/SIGTERM during a batch run only set a flag, checked between frames.
#include <csignal>

#include <catch2/catch.hpp>

#include "stream/interrupt.h"

using namespace hv;

TEST_CASE("a signal is recorded instead of ending the process", "[stream][interrupt]") {
  reset_interrupt();
  install_interrupt_handlers();
  CHECK_FALSE(interrupt_requested());
  std::raise(SIGTERM);  // with the default action this would end the test run
  CHECK(interrupt_signal() == SIGTERM);
  CHECK(interrupt_requested());
  reset_interrupt();
  install_interrupt_handlers();
  std::raise(SIGINT);
  CHECK(interrupt_signal() == SIGINT);
  remove_interrupt_handlers();
  reset_interrupt();
  CHECK_FALSE(interrupt_requested());
}
