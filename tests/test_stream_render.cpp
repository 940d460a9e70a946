// The cache hierarchy as the frame loop's step source: per-frame cache stats and the share of
// load time hidden, an unreadable step failing only its frames, and an interrupted run that
// leaves only complete frames and is finished by a rerun that fetches only the missing steps.
#include <csignal>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/interrupt.h"
#include "frame_loop_fixture.h"
#include "render/cached_step_source.h"
#include "render/frame_loop.h"
#include "test_stream_fakes.h"
#include "tool_run.h"

using namespace hv;
using hv::test::fresh_dir;
namespace fs = std::filesystem;

using hv::test::loop_options;
using hv::test::tiny_scene;

namespace {

// Paints each frame with its step (make_fake_step: every value equals the step), so the test
// sees which step each frame was given; optionally raises a signal while rendering one frame.
class StepPainter final : public FrameRenderer {
 public:
  void set_step(const StepView& step, const StepView* device_copy) override {
    current_ = step.vertex_values.empty() ? -1.0f : step.vertex_values[0];
    device_steps.push_back(device_copy == nullptr || device_copy->vertex_values.empty()
                               ? -1
                               : static_cast<int64_t>(device_copy->vertex_values[0]));
    shared_memory +=
        device_copy != nullptr && device_copy->vertex_values.data() == step.vertex_values.data();
  }
  FrameImage render(const CameraView& camera, const RenderSettings&) override {
    if (rendered == raise_at) std::raise(SIGINT);
    ++rendered;
    steps.push_back(static_cast<int64_t>(current_));
    FrameImage image;
    image.width = camera.width;
    image.height = camera.height;
    const size_t n = static_cast<size_t>(camera.width) * camera.height;
    image.rgba.assign(n, Vec4f{0.1f * current_, 0.0f, 0.0f, 1.0f});
    image.depth.assign(n, 1.0f);
    return image;
  }
  std::vector<int64_t> steps;
  std::vector<int64_t> device_steps;  // per set_step: the device copy's step, -1 without one
  int shared_memory = 0;              // set_steps whose device copy was the host memory
  int rendered = 0;
  int raise_at = -1;

 private:
  float current_ = -1.0f;
};

FrameLoopOptions options_for(const fs::path& dir, std::vector<int64_t> schedule) {
  FrameLoopOptions options = loop_options(dir, "f.%04d.png", std::move(schedule));
  options.field = "pressure";
  options.data_range = ScalarRange{0.0f, 1.0f};
  options.progress = "never";
  return options;
}

// The loader of FakeLoader, recording which steps it was asked for.
struct RecordingLoader {
  test::FakeLoader fake;
  std::mutex mutex;
  std::multiset<int64_t> asked;
  StepLoader loader() {
    StepLoader inner = fake.loader();
    return [this, inner](int64_t step, LoadTimes& times, bool page_locked) {
      {
        std::lock_guard lock(mutex);
        asked.insert(step);
      }
      return inner(step, times, page_locked);
    };
  }
};

}  // namespace

TEST_CASE("the cache feeds the frame loop with per-frame stats", "[stream][stream_render]") {
  const fs::path dir = fresh_dir("stream_loop");
  RecordingLoader loads;
  // Room for two steps of four, so the loop's prefetching must evict.
  CachedStepSource source(loads.loader(), 4, {.host_capacity = 2 * 4096});
  StepPainter renderer;
  const FrameLoopOptions options = options_for(dir, {0, 0, 1, 2, 3, 3});
  const FrameLoopResult result = run_frame_loop(tiny_scene(), options, source, renderer);
  CHECK(result.rendered == 6);
  CHECK(result.exit_code() == ExitCode::ok);
  CHECK(renderer.steps == std::vector<int64_t>{0, 0, 1, 2, 3, 3});
  CHECK(loads.asked == std::multiset<int64_t>{0, 1, 2, 3});  // each step read once
  for (const FrameRecord& record : result.frames) REQUIRE(record.cache.has_value());
  // A held step's second frame reports no load of its own.
  CHECK(result.frames[0].cache->read_s > 0.0);
  CHECK(result.frames[1].cache->read_s == 0.0);
  CHECK(result.frames[1].cache->source == CacheLevel::l2);
  CHECK(result.frames[4].bytes_read == 4096);
  REQUIRE(source.cache() != nullptr);
  CHECK(source.cache()->counters().peak_host_bytes <= 2 * 4096);

  const std::string stats_path = (dir / "stats.json").string();
  write_frame_stats(stats_path, tiny_scene(), options, result, "run.hvs");
  std::ifstream in(stats_path);
  const nlohmann::json stats = nlohmann::json::parse(in);
  REQUIRE(stats["frames"].size() == 6);
  for (const auto& frame : stats["frames"]) {
    CHECK(frame.contains("wait_ms"));
    CHECK(frame.contains("upload_ms"));
    const std::string where = frame["source"];
    CHECK((where == "L2" || where == "disk"));
  }
  CHECK(stats["frames"][0]["read_ms"].get<double>() == Approx(1.0));
  CHECK(stats["frames"][0]["decompress_ms"].get<double>() == Approx(2.0));
  const double hidden = stats["totals"]["load_hidden_share"];
  CHECK(hidden >= 0.0);
  CHECK(hidden <= 1.0);
  CHECK(stats["totals"]["cache_load_ms"].get<double>() >= 4 * 3.0);
}

TEST_CASE("with a GPU level the renderer gets each step's host and device copies",
          "[stream][stream_render]") {
  const fs::path dir = fresh_dir("stream_loop_device");
  RecordingLoader loads;
  test::FakeDeviceLevel device(1ull << 30);
  CachedStepSource source(
      loads.loader(), 4,
      {.host_capacity = 2 * 4096, .device_capacity = 2 * 4096, .device = &device});
  StepPainter renderer;
  const FrameLoopResult result =
      run_frame_loop(tiny_scene(), options_for(dir, {0, 1, 1, 2, 3}), source, renderer);
  CHECK(result.rendered == 5);
  CHECK(renderer.steps == std::vector<int64_t>{0, 1, 1, 2, 3});
  CHECK(renderer.device_steps == std::vector<int64_t>{0, 1, 2, 3});  // one set_step per step
  CHECK(renderer.shared_memory == 0);
  CHECK(device.uploads == 4);
  CHECK(result.frames[2].cache->source == CacheLevel::l1);
}

TEST_CASE("with the cache an unreadable step fails its frames and the rest render",
          "[stream][stream_render]") {
  const fs::path dir = fresh_dir("stream_loop_partial");
  RecordingLoader loads;
  loads.fake.corrupt = {1};
  CachedStepSource source(loads.loader(), 3, {.host_capacity = 1 << 20});
  StepPainter renderer;
  const FrameLoopResult result =
      run_frame_loop(tiny_scene(), options_for(dir, {0, 1, 2, 1, 0}), source, renderer);
  CHECK(result.rendered == 3);
  CHECK(result.failed == 2);
  CHECK(result.exit_code() == ExitCode::partial);
  CHECK(result.frames[1].error_code == ExitCode::corrupt_store);
  CHECK_THAT(result.frames[3].error, Catch::Contains("step_0001.chunk"));
  CHECK(renderer.steps == std::vector<int64_t>{0, 2, 0});
  CHECK_FALSE(fs::exists(dir / "f.0001.png"));
  CHECK(fs::exists(dir / "f.0004.png"));
}

TEST_CASE("an interrupted run keeps only complete frames and a rerun finishes it",
          "[stream][stream_render][interrupt]") {
  const fs::path dir = fresh_dir("stream_loop_interrupt");
  reset_interrupt();
  const std::vector<int64_t> schedule{0, 1, 2, 3, 4, 5};
  {
    RecordingLoader loads;
    CachedStepSource source(loads.loader(), 6, {.host_capacity = 3 * 4096});
    StepPainter renderer;
    renderer.raise_at = 2;  // SIGINT arrives while frame 2 renders
    const FrameLoopResult result =
        run_frame_loop(tiny_scene(), options_for(dir, schedule), source, renderer);
    CHECK(result.interrupted_by == SIGINT);
    CHECK(result.rendered == 3);  // frame 2 is finished, nothing after it is started
    CHECK(result.exit_code() == ExitCode::interrupted);  // 130
  }
  reset_interrupt();
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) names.insert(entry.path().filename());
  CHECK(names == std::set<std::string>{"f.0000.png", "f.0001.png", "f.0002.png"});
  for (const std::string& name : names) CHECK(fs::file_size(dir / name) > 0);

  RecordingLoader loads;
  CachedStepSource source(loads.loader(), 6, {.host_capacity = 3 * 4096});
  StepPainter renderer;
  const FrameLoopResult rerun =
      run_frame_loop(tiny_scene(), options_for(dir, schedule), source, renderer);
  CHECK(rerun.interrupted_by == 0);
  CHECK(rerun.skipped == 3);
  CHECK(rerun.rendered == 3);
  CHECK(rerun.exit_code() == ExitCode::ok);
  CHECK(renderer.steps == std::vector<int64_t>{3, 4, 5});
  // The frames kept were not fetched again.
  CHECK(loads.asked == std::multiset<int64_t>{3, 4, 5});
  CHECK(fs::exists(dir / "f.0005.png"));
}

TEST_CASE("frames on one step share one lease in the cached source", "[stream][stream_render]") {
  RecordingLoader loads;
  CachedStepSource source(loads.loader(), 3, {.host_capacity = 4096});  // room for one step
  source.set_schedule({0, 0, kSkippedFrame, 1, 1, 2});
  const AcquiredStep first = source.acquire(0, 0);
  const AcquiredStep second = source.acquire(1, 0);
  CHECK(first.owner == second.owner);  // the loop keeps the renderer's data for the step
  CHECK(second.cache->source == CacheLevel::l2);
  CHECK(second.view.vertex_values[0] == 0.0f);
  // A different step with room for one: the held step is let go first, so this cannot wait on
  // it forever.
  const AcquiredStep third = source.acquire(3, 1);
  CHECK(third.owner != first.owner);
  CHECK(third.view.vertex_values[0] == 1.0f);
  CHECK(third.time == 0.5);
  CHECK(source.acquire(5, 2).view.vertex_values[0] == 2.0f);
  CHECK(source.cache()->counters().peak_host_bytes <= 4096);
}
