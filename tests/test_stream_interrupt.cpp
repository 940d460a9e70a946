// SIGINT/SIGTERM during a batch run only set a flag, checked between frames; the previous
// actions come back afterwards.
#include <csignal>

#include <catch2/catch.hpp>

#include "stream/interrupt.h"

using namespace hv;

namespace {
extern "C" void count_signal(int) {}
}  // namespace

TEST_CASE("a signal is recorded instead of ending the process", "[stream][interrupt]") {
  reset_interrupt();
  struct sigaction mine {};
  mine.sa_handler = count_signal;
  sigemptyset(&mine.sa_mask);
  struct sigaction before {};
  sigaction(SIGTERM, &mine, &before);
  {
    InterruptGuard guard;
    CHECK_FALSE(interrupt_requested());
    std::raise(SIGTERM);  // with the default action this would end the test run
    CHECK(interrupt_signal() == SIGTERM);
    reset_interrupt();
    std::raise(SIGINT);
    CHECK(interrupt_signal() == SIGINT);
  }
  struct sigaction after {};
  sigaction(SIGTERM, nullptr, &after);
  CHECK(after.sa_handler == count_signal);  // the guard gave the previous action back
  sigaction(SIGTERM, &before, nullptr);
  reset_interrupt();
  CHECK_FALSE(interrupt_requested());
}
