// Skipped tests that say so. Catch2 v2 has no SKIP: a test that cannot run here (no GPU, no
// ffmpeg, no font) calls skip(why), which warns with the reason and returns; the runner
// (catch_main.cpp) exits with kSkipExitCode when every test case it ran skipped, and CTest
// (tests/CMakeLists.txt, SKIP_RETURN_CODE) then reports the test as skipped, not passed.
#pragma once

#include <string>

#include <catch2/catch.hpp>

namespace hv::test {

inline constexpr int kSkipExitCode = 77;

// Marks the running test case skipped (catch_main.cpp counts it).
void mark_skipped();

inline void skip(const std::string& why) {
  WARN("skipped: " << why);
  mark_skipped();
}

}  // namespace hv::test
