// SIGINT and SIGTERM to hv-preprocess: the steps in flight are finished, no step is started
// after the signal, the run's temporaries and lock are gone, the exit is 130/143, and
// --resume finishes the store to the bytes of an uninterrupted run. A second signal ends the
// process at once; what it leaves is resumed the same way. The signals are real, raised inside
// the tool once a given number of chunks is written (HV_TEST_KILL_AFTER_CHUNKS), so that the
// point is the same every run; one more is sent from outside at a moment of the run.
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>

#include <catch2/catch.hpp>

#include "fault_fixture.h"

namespace fs = std::filesystem;
using namespace hv;
using hv::test::files_of;
using hv::test::leftovers_in;
using hv::test::run_tool;
using hv::test::ToolRun;

namespace {

ToolRun preprocess(const std::string& series, const fs::path& store, const std::string& flags,
                   const std::string& env = {}) {
  return run_tool("hv-preprocess",
                  series + " -o " + store.string() + " --progress never -j 2" + flags, env);
}

}  // namespace

TEST_CASE("SIGINT and SIGTERM stop hv-preprocess cleanly with 130 and 143",
          "[preprocess][interrupt][fault]") {
  const std::string series = test::tiny_series(4);
  const fs::path dir = test::fresh_dir("preprocess_signals");
  const fs::path whole = dir / "whole.hvs";
  REQUIRE(preprocess(series, whole, " -q").code == 0);
  const auto expected = files_of(whole);

  for (const auto& [name, code] : {std::pair<std::string, int>{"INT", 130}, {"TERM", 143}}) {
    INFO("SIG" << name);
    const fs::path store = dir / ("sig" + name + ".hvs");
    const ToolRun stopped = preprocess(series, store, " --in-flight 1",
                                       "HV_TEST_KILL_AFTER_CHUNKS=2 HV_TEST_SIGNAL=" + name);
    INFO(stopped.output);
    CHECK(stopped.code == code);
    CHECK_THAT(stopped.output,
               Catch::Contains("interrupted by SIG" + name) && Catch::Contains("--resume"));
    CHECK(!fs::exists(store / "manifest.json"));
    CHECK(leftovers_in(store).empty());  // no temporary, no lock
    // One step in flight: step 1 (the second chunk) was the last one started.
    CHECK(fs::exists(store / "step_000001.chunk"));
    CHECK(!fs::exists(store / "step_000002.chunk"));
    const ToolRun resumed = preprocess(series, store, " -q --resume");
    INFO(resumed.output);
    REQUIRE(resumed.code == 0);
    CHECK(files_of(store) == expected);
  }
}

TEST_CASE("a second signal ends hv-preprocess at once; the store still resumes",
          "[preprocess][interrupt][fault]") {
  const std::string series = test::tiny_series(4);
  const fs::path dir = test::fresh_dir("preprocess_signal_twice");
  const fs::path whole = dir / "whole.hvs";
  REQUIRE(preprocess(series, whole, " -q").code == 0);
  const fs::path store = dir / "twice.hvs";
  const test::Spawned run = test::spawn_tool(
      "hv-preprocess", {series, "-o", store.string(), "--progress", "never"},
      (dir / "twice.log").string(),
      {"HV_TEST_KILL_AFTER_CHUNKS=2", "HV_TEST_SIGNAL=INT", "HV_TEST_SIGNAL_TWICE=1"});
  const ToolRun stopped = test::wait_tool(run);
  CHECK(stopped.code == 128 + SIGINT);  // ended by the signal itself: no cleanup message
  CHECK_THAT(stopped.output, !Catch::Contains("interrupted by"));
  CHECK(!fs::exists(store / "manifest.json"));
  const ToolRun resumed = preprocess(series, store, " -q --resume");
  INFO(resumed.output);
  REQUIRE(resumed.code == 0);
  CHECK(files_of(store) == files_of(whole));
}

TEST_CASE("SIGTERM from outside in the middle of hv-preprocess", "[preprocess][interrupt][fault]") {
  const std::string series = test::tiny_series(4);
  const fs::path dir = test::fresh_dir("preprocess_sigterm");
  const fs::path store = dir / "run.hvs";
  const test::Spawned run = test::spawn_tool(
      "hv-preprocess", {series, "-o", store.string(), "--progress", "never", "--in-flight", "1"},
      (dir / "run.log").string());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(store / "step_000000.chunk") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ::kill(run.pid, SIGTERM);
  const ToolRun stopped = test::wait_tool(run);
  INFO(stopped.output);
  CHECK((stopped.code == 143 || stopped.code == 0));  // 0: it had finished already
  if (stopped.code == 143) CHECK(!fs::exists(store / "manifest.json"));
  CHECK(leftovers_in(store).empty());
  REQUIRE(preprocess(series, store, " -q --resume").code == 0);
  CHECK(hv::test::store_problems(store.string()).empty());
}
