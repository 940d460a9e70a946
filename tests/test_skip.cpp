// Skipped tests are reported as skipped: the runner exits kSkipExitCode when each test case it
// ran skipped, so that CTest (SKIP_RETURN_CODE) does not count them as passed.
#include <cstdlib>
#include <string>

#include <sys/wait.h>

#include <catch2/catch.hpp>

#include "skip.h"

// Hidden (the "." tag): run only by name, by the test below.
TEST_CASE("a test that skips", "[.skip_probe]") {
  hv::test::skip("probing the skip report");
}

TEST_CASE("a test that skips makes the runner exit with the skip code", "[skip]") {
  const std::string runner = std::string(HV_TEST_BINARY_DIR) + "/tests/hv_tests";
  const int skipped = std::system((runner + " '[.skip_probe]' > /dev/null 2>&1").c_str());
  REQUIRE(WIFEXITED(skipped));
  CHECK(WEXITSTATUS(skipped) == hv::test::kSkipExitCode);
  // With a test that ran as well, the run passes (0).
  const int mixed = std::system((runner + " '[.skip_probe],[parse]' > /dev/null 2>&1").c_str());
  REQUIRE(WIFEXITED(mixed));
  CHECK(WEXITSTATUS(mixed) == 0);
}
