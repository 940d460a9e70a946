// The Catch2 runner of every test binary: Catch's own main, plus skipped tests reported as such
// (tests/skip.h): when each test case that ran called skip(), the exit code is kSkipExitCode,
// which CTest shows as "Skipped" instead of "Passed".
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>

#include "skip.h"

namespace {

int g_cases_run = 0;
int g_cases_skipped = 0;
bool g_current_skipped = false;

struct SkipListener : Catch::TestEventListenerBase {
  using TestEventListenerBase::TestEventListenerBase;
  void testCaseStarting(const Catch::TestCaseInfo&) override { g_current_skipped = false; }
  void testCaseEnded(const Catch::TestCaseStats&) override {
    ++g_cases_run;
    if (g_current_skipped) ++g_cases_skipped;
  }
};

}  // namespace

CATCH_REGISTER_LISTENER(SkipListener)

namespace hv::test {
void mark_skipped() {
  g_current_skipped = true;
}
}  // namespace hv::test

int main(int argc, char* argv[]) {
  const int result = Catch::Session().run(argc, argv);
  if (result == 0 && g_cases_run > 0 && g_cases_skipped == g_cases_run)
    return hv::test::kSkipExitCode;
  return result;
}
