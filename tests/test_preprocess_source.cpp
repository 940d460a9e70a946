// preprocess_source over steps made in memory (the tiny turbine): what a failure in one step
// leaves of the others.
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "preprocess/preprocess.h"
#include "store_fixture.h"
#include "synth/turbine_series.h"

using namespace hv;
namespace fs = std::filesystem;

namespace {

std::string file_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace

TEST_CASE("a step under way when another fails is finished whole", "[preprocess]") {
  hv::test::TempDir dir("preprocess_source_failure");
  const TurbineGenerator generator(turbine_case(SynthSize::tiny), 1, 0.0);
  StepSource source;
  source.name = "tiny turbine";
  for (int s = 0; s < 3; ++s) {
    source.source_steps.push_back(s);
    source.times.push_back(generator.time_of(s));
  }
  source.variables.push_back({"pressure", Association::point, Association::cell, true, true});
  std::mutex mutex;
  std::condition_variable changed;
  bool failed = false, hold_step_2 = false;
  source.read = [&](int64_t index, uint64_t* flipped) {
    *flipped = 0;
    if (index == 2 && hold_step_2) {
      // Step 2 starts its work only once step 1's failure is under way.
      std::unique_lock<std::mutex> lock(mutex);
      changed.wait_for(lock, std::chrono::seconds(20), [&] { return failed; });
    }
    return generator.make_step(int(index));
  };
  PreprocessOptions options;
  options.steps_in_flight = 2;
  options.codec = Codec::zstd;
  options.output = dir.str("whole.hvs");
  preprocess_source(source, options);

  hold_step_2 = true;
  options.output = dir.str("part.hvs");
  options.after_chunk = [&](uint64_t written) {
    if (written != 2) return;
    {
      std::lock_guard<std::mutex> lock(mutex);
      failed = true;
    }
    changed.notify_all();
    fail(ExitCode::runtime, "injected failure after {} chunks", written);
  };
  CHECK_THROWS_WITH(preprocess_source(source, options), Catch::Contains("injected failure"));
  // Step 2 was under way: it is finished, and its chunk is the uninterrupted run's (so that
  // --resume rightly keeps it). Cancelled parallel loops inside it once left it incomplete.
  for (const char* name : {"step_000001.chunk", "step_000002.chunk"}) {
    INFO(name);
    const fs::path part = fs::path(dir.str("part.hvs")) / name;
    REQUIRE(fs::exists(part));
    CHECK(file_bytes(part) == file_bytes(fs::path(dir.str("whole.hvs")) / name));
  }
}
