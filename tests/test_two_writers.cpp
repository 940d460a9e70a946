// Two hv-preprocess runs on one store at the same time (issue 22): every time one store that
// verifies, the other run refused with a clear message (exit 2) or, with --force/--resume
// after the first finished, a second run that leaves a store that verifies too; never an exit
// 0 with a damaged store, never a store gone. HV_TWO_WRITERS_RUNS sets the number of rounds
// (default 6; the figure is 50, docs/reliability.md has that run).
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include "fault_fixture.h"

namespace fs = std::filesystem;
using namespace hv;
using hv::test::leftovers_in;
using hv::test::spawn_tool;
using hv::test::store_problems;
using hv::test::ToolRun;
using hv::test::wait_tool;

TEST_CASE("two writers of one store: one store that verifies, or a clear refusal",
          "[fault][writers]") {
  const std::string series = test::tiny_series(2);
  const fs::path dir = test::fresh_dir("two_writers");
  const char* runs_text = std::getenv("HV_TWO_WRITERS_RUNS");
  const int rounds = runs_text != nullptr ? std::max(1, std::atoi(runs_text)) : 6;
  std::mt19937 rng(22);
  std::uniform_int_distribution<int> delay_ms(0, 600);
  const std::vector<std::vector<std::string>> modes{{}, {"--force"}, {"--resume"}};
  int both_ok = 0, one_refused = 0, by_lock = 0, by_store = 0;
  for (int round = 0; round < rounds; ++round) {
    const std::vector<std::string>& mode = modes[size_t(round) % modes.size()];
    const fs::path store = dir / "run.hvs";
    fs::remove_all(store);
    std::vector<std::string> args{series,       "-o",    store.string(), "-q",
                                  "--progress", "never", "-j",           "1"};
    args.insert(args.end(), mode.begin(), mode.end());
    // The second starts at once or a little later, so that it meets the first at start-up,
    // in the middle of its run and after it finished.
    const int delay = round < 3 ? 0 : delay_ms(rng);
    const test::Spawned first = spawn_tool("hv-preprocess", args, (dir / "a.log").string());
    if (delay > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay));
    const test::Spawned second = spawn_tool("hv-preprocess", args, (dir / "b.log").string());
    const ToolRun a = wait_tool(first);
    const ToolRun b = wait_tool(second);
    INFO("round " << round << (mode.empty() ? "" : " " + mode[0]) << ", second after " << delay
                  << " ms\nfirst (" << a.code << "): " << a.output << "\nsecond (" << b.code
                  << "): " << b.output);
    for (const ToolRun* run : {&a, &b}) {
      CHECK((run->code == 0 || run->code == 2));
      if (run->code == 2) {
        CHECK_THAT(run->output, Catch::Contains("another writer is at work") ||
                                    Catch::Contains("a store exists there"));
        (run->output.find("another writer") != std::string::npos ? by_lock : by_store) += 1;
      }
    }
    CHECK((a.code == 0 || b.code == 0));                    // one of them made the store
    if (mode.empty()) CHECK((a.code != 0 || b.code != 0));  // and without --force only one
    CHECK(store_problems(store.string()).empty());
    CHECK(leftovers_in(store).empty());
    (a.code == 0 && b.code == 0 ? both_ok : one_refused) += 1;
  }
  CHECK(one_refused > 0);
  WARN(rounds << " rounds: " << one_refused << " with one run refused (" << by_lock
              << " by the lock, " << by_store << " finding the finished store), " << both_ok
              << " with both runs finishing (--force/--resume after the first); every store "
                 "verified");
}
