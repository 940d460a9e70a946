// SIGKILL at points spread over a run of each tool: hv-preprocess (the store is unfinished or
// verifies, and --resume gives the bytes of an uninterrupted run), hv-render (only complete
// frames; a rerun removes what the killed run left and finishes), hv-inspect (the store is
// never touched, a slice is whole or absent). The points are fractions of the tool's own
// duration, measured first, with a seeded jitter, so that a test run covers start-up, the
// middle and the end.
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include "fault_fixture.h"
#include "image/image_output.h"

namespace fs = std::filesystem;
using namespace hv;
using hv::test::files_of;
using hv::test::leftovers_in;
using hv::test::run_tool;
using hv::test::spawn_tool;
using hv::test::store_problems;
using hv::test::ToolRun;
using hv::test::wait_tool;

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kKills = 6;

double seconds_of(const std::function<void()>& fn) {
  const auto start = Clock::now();
  fn();
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// The moments to kill at: spread over [0, 1.1) of `duration`, jittered with a fixed seed.
std::vector<double> kill_times(double duration, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(0.0, 1.0);
  std::vector<double> times;
  for (int i = 0; i < kKills; ++i) times.push_back(duration * 1.1 * (i + jitter(rng)) / kKills);
  return times;
}

// Starts `tool`, kills it after `seconds` (unless it finished), and returns how it ended.
ToolRun kill_after(const std::string& tool, const std::vector<std::string>& args, double seconds,
                   const std::string& log) {
  const test::Spawned spawned = spawn_tool(tool, args, log);
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  ::kill(spawned.pid, SIGKILL);
  return wait_tool(spawned);
}

}  // namespace

TEST_CASE("hv-preprocess killed anywhere: unfinished or intact, and resumed to the same bytes",
          "[fault][kill]") {
  const std::string series = test::tiny_series(3);
  const fs::path dir = test::fresh_dir("fault_kill_preprocess");
  const std::vector<std::string> common{"-q", "--progress", "never", "-j", "2"};
  auto args_for = [&](const fs::path& store, std::vector<std::string> extra) {
    std::vector<std::string> args{series, "-o", store.string()};
    args.insert(args.end(), common.begin(), common.end());
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  };
  const fs::path whole = dir / "whole.hvs";
  const double duration = seconds_of([&] {
    const ToolRun run =
        wait_tool(spawn_tool("hv-preprocess", args_for(whole, {}), (dir / "whole.log").string()));
    REQUIRE(run.code == 0);
  });
  const auto expected = files_of(whole);
  int finished = 0;
  for (const double at : kill_times(duration, 22)) {
    INFO("killed after " << at << " s of " << duration << " s");
    const fs::path store = dir / "killed.hvs";
    fs::remove_all(store);
    const ToolRun killed =
        kill_after("hv-preprocess", args_for(store, {}), at, (dir / "killed.log").string());
    if (killed.code == 0) ++finished;
    if (fs::exists(store / "manifest.json")) {
      CHECK(store_problems(store.string()).empty());  // a manifest means a complete store
    }
    if (!fs::exists(store)) continue;  // killed before it made the directory
    const ToolRun resumed = wait_tool(
        spawn_tool("hv-preprocess", args_for(store, {"--resume"}), (dir / "resumed.log").string()));
    INFO(resumed.output);
    REQUIRE(resumed.code == 0);
    CHECK(files_of(store) == expected);  // leftovers and the stale lock removed, same bytes
  }
  CHECK(finished < kKills);  // most kills landed inside the run
}

TEST_CASE("hv-render killed anywhere: only whole frames, and a rerun cleans up and finishes",
          "[fault][kill]") {
  const std::string series = test::tiny_series(3);
  const fs::path dir = test::fresh_dir("fault_kill_render");
  const fs::path store = dir / "run.hvs";
  REQUIRE(run_tool("hv-preprocess", series + " -q -o " + store.string()).code == 0);
  auto args_for = [&](const fs::path& frames) {
    return std::vector<std::string>{store.string(),
                                    "--size",
                                    "48x32",
                                    "--progress",
                                    "never",
                                    "-j",
                                    "2",
                                    "-o",
                                    (frames / "f.%02d.png").string()};
  };
  const fs::path clean = dir / "clean";
  const double duration = seconds_of([&] {
    REQUIRE(
        wait_tool(spawn_tool("hv-render", args_for(clean), (dir / "clean.log").string())).code ==
        0);
  });
  const auto expected = files_of(clean);
  REQUIRE(expected.size() == 3);
  for (const double at : kill_times(duration, 7)) {
    INFO("killed after " << at << " s of " << duration << " s");
    const fs::path frames = dir / "frames";
    fs::remove_all(frames);
    fs::create_directories(frames);
    kill_after("hv-render", args_for(frames), at, (dir / "killed.log").string());
    for (const auto& [name, bytes] : files_of(frames)) {
      if (parse_temporary_name(name)) continue;  // what the rerun must remove
      INFO(name);
      REQUIRE(expected.count(name) == 1);
      CHECK(bytes == expected.at(name));  // a frame there is a whole frame
    }
    const ToolRun rerun =
        wait_tool(spawn_tool("hv-render", args_for(frames), (dir / "rerun.log").string()));
    INFO(rerun.output);
    REQUIRE(rerun.code == 0);
    CHECK(files_of(frames) == expected);
  }
}

TEST_CASE("hv-inspect killed anywhere never touches the store; a slice is whole or absent",
          "[fault][kill]") {
  const std::string series = test::tiny_series(2);
  const fs::path dir = test::fresh_dir("fault_kill_inspect");
  const fs::path store = dir / "run.hvs";
  REQUIRE(run_tool("hv-preprocess", series + " -q -o " + store.string()).code == 0);
  const auto before = files_of(store);
  const fs::path out = dir / "out";
  fs::create_directories(out);
  const std::vector<std::string> verify{store.string(), "--verify"};
  const std::vector<std::string> slice{store.string(), "--slice", "z=0", "-o",
                                       (out / "s.png").string()};
  for (const auto& args : {verify, slice}) {
    const double duration = seconds_of([&] {
      REQUIRE(wait_tool(spawn_tool("hv-inspect", args, (dir / "clean.log").string())).code == 0);
    });
    fs::remove(out / "s.png");
    for (const double at : kill_times(duration, 3)) {
      INFO("killed after " << at << " s of " << duration << " s");
      kill_after("hv-inspect", args, at, (dir / "killed.log").string());
      CHECK(files_of(store) == before);
      if (fs::exists(out / "s.png")) CHECK(read_image((out / "s.png").string()).width > 0);
    }
  }
  // A slice again removes what the killed ones left beside it.
  REQUIRE(wait_tool(spawn_tool("hv-inspect", slice, (dir / "last.log").string())).code == 0);
  CHECK(leftovers_in(out).empty());
}
