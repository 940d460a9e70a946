// lib/core/interrupt.h: SIGINT/SIGTERM during a batch run only set a flag, checked between
// pieces of work; the previous actions come back afterwards; a second signal ends the process.
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>

#include <catch2/catch.hpp>

#include "core/interrupt.h"

using namespace hv;

namespace {
extern "C" void count_signal(int) {}
}  // namespace

TEST_CASE("a signal is recorded instead of ending the process", "[core][interrupt]") {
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
  }
  reset_interrupt();
  {
    InterruptGuard guard;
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

TEST_CASE("a second signal of either kind ends the process at once", "[core][interrupt]") {
  const pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    InterruptGuard guard;
    std::raise(SIGINT);
    if (interrupt_signal() != SIGINT) _exit(3);
    std::raise(SIGTERM);  // the default action: the child ends here
    _exit(4);
  }
  int status = 0;
  REQUIRE(waitpid(child, &status, 0) == child);
  CHECK(WIFSIGNALED(status));
  CHECK(WTERMSIG(status) == SIGTERM);
}

TEST_CASE("a signal's exit code is 128 plus its number", "[core][interrupt]") {
  CHECK(exit_code_for_signal(SIGINT) == ExitCode::interrupted);
  CHECK(static_cast<int>(exit_code_for_signal(SIGINT)) == 130);
  CHECK(static_cast<int>(exit_code_for_signal(SIGTERM)) == 143);
  CHECK(exit_code_for_signal(SIGTERM) == ExitCode::terminated);
}
