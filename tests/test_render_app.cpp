// The frame loop behind hv-render: output naming, the frame-to-step schedule, keeping existing
// frames, failed frames (exit 5 and the stats file), EXR metadata per frame. The loop is
// driven here with a step source and a renderer made in the test, so that what each frame
// received can be checked exactly.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "frame_loop_fixture.h"
#include "image/image_output.h"
#include "render/frame_loop.h"
#include "tool_run.h"

using namespace hv;
namespace fs = std::filesystem;

using hv::test::loop_options;
using hv::test::tiny_scene;

namespace {

using hv::test::fresh_dir;

// Step s has values in [s, 2s + 1] and time 0.5 s; the steps in `broken` cannot be read.
StepArrays make_step(int64_t step) {
  StepArrays h;
  h.step_index = step;
  h.time = 0.5 * static_cast<double>(step);
  h.field = std::string("p");
  h.value_min = static_cast<float>(step);
  h.value_max = static_cast<float>(2 * step + 1);
  h.domain.extend(Vec3f{-1, -1, -1});
  h.domain.extend(Vec3f{1, 1, 1});
  return h;
}

// Paints each frame from what it was given: red = step / 10, green = the camera's x, alpha
// 0.5; depth = the step. Records the settings' range and the steps it was handed.
class RecordingRenderer final : public FrameRenderer {
 public:
  void set_step(const StepView& step, const StepView*) override {
    current_ = static_cast<float>(step.value_min);  // make_step: value_min == step
    set_steps.push_back(static_cast<int64_t>(current_));
  }
  FrameImage render(const CameraView& camera, const RenderSettings& settings) override {
    ranges.push_back({settings.tf_min, settings.tf_max});
    FrameImage image;
    image.width = camera.width;
    image.height = camera.height;
    const size_t n = static_cast<size_t>(camera.width) * camera.height;
    image.rgba.assign(n, Vec4f{0.05f * current_ + offset, 0.0f, 0.0f, 0.5f});
    image.depth.assign(n, current_);
    image.stats.rays = n;
    image.stats.nan_samples = 3;
    return image;
  }
  std::vector<int64_t> set_steps;
  std::vector<ScalarRange> ranges;
  float current_ = -1.0f;
  float offset = 0.0f;
};

FrameLoopOptions options_for(const fs::path& dir, std::vector<int64_t> schedule) {
  FrameLoopOptions options = loop_options(dir, "f.%04d.exr", std::move(schedule));
  options.png = true;
  options.step_times = {0.0, 0.5, 1.0, 1.5};
  options.field = std::string("p");
  options.data_range = ScalarRange{0.0f, 1.0f};  // step 0's (make_step)
  options.progress = "never";
  return options;
}

// Records the schedule it is given, then reads like DirectStepSource.
class ScheduleRecorder final : public FrameStepSource {
 public:
  explicit ScheduleRecorder(FrameStepSource& inner) : inner_(inner) {}
  void set_schedule(const std::vector<int64_t>& schedule) override { seen = schedule; }
  AcquiredStep acquire(int64_t frame, int64_t step) override { return inner_.acquire(frame, step); }
  std::vector<int64_t> seen;

 private:
  FrameStepSource& inner_;
};

DirectStepSource counting_source(std::map<int64_t, int>& loads, std::vector<int64_t> broken = {}) {
  return DirectStepSource([&loads, broken](int64_t step, uint64_t& bytes) {
    for (int64_t b : broken)
      if (b == step) fail(ExitCode::corrupt_store, "step_{:06d}.chunk: checksum mismatch", step);
    ++loads[step];
    bytes += 1000 + static_cast<uint64_t>(step);
    return pack(make_step(step));
  });
}

}  // namespace

TEST_CASE("frame patterns are printf-style with one integer conversion", "[render_app]") {
  CHECK(format_frame_path("frames/f.%04d.exr", 7) == "frames/f.0007.exr");
  CHECK(format_frame_path("f%d.png", 12) == "f12.png");
  CHECK(format_frame_path("f.%3d.png", 5) == "f.  5.png");
  CHECK(format_frame_path("a%%b.%02d.exr", 123) == "a%b.123.exr");
  using Catch::Contains;
  CHECK_THROWS_WITH(check_frame_pattern("f.exr"), Contains("\"f.exr\": needs a frame-number"));
  CHECK_THROWS_WITH(check_frame_pattern("f.%d.%d.exr"), Contains("more than one"));
  CHECK_THROWS_WITH(check_frame_pattern("f.%s.exr"), Contains("integer conversion"));
  CHECK_THROWS_WITH(check_frame_pattern("f.%04d.tif"), Contains("must end in .exr or .png"));
  try {
    check_frame_pattern("f.exr");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::usage);
  }
}

TEST_CASE("the schedule wraps or clamps the listed steps", "[render_app]") {
  CHECK(make_schedule({3, 5, 7}, 0, StepMode::wrap) == std::vector<int64_t>{3, 5, 7});
  CHECK(make_schedule({3, 5, 7}, 7, StepMode::wrap) == std::vector<int64_t>{3, 5, 7, 3, 5, 7, 3});
  CHECK(make_schedule({3, 5, 7}, 5, StepMode::clamp) == std::vector<int64_t>{3, 5, 7, 7, 7});
  CHECK(make_schedule({3, 5, 7}, 2, StepMode::clamp) == std::vector<int64_t>{3, 5});
}

TEST_CASE("the frame loop writes numbered frames with their step, time and camera",
          "[render_app]") {
  const fs::path dir = fresh_dir("loop_basic");
  Scene scene = tiny_scene();
  std::map<int64_t, int> loads;
  DirectStepSource source = counting_source(loads);
  RecordingRenderer renderer;
  // Steps 2, 2, 3: a repeated step is read once and handed to the renderer once.
  FrameLoopOptions options = options_for(dir, {2, 2, 3});
  options.data_range = ScalarRange{2.0f, 5.0f};
  const FrameLoopResult result = run_frame_loop(scene, options, source, renderer);
  CHECK(result.exit_code() == ExitCode::ok);
  CHECK(result.rendered == 3);
  CHECK(loads == std::map<int64_t, int>{{2, 1}, {3, 1}});
  CHECK(renderer.set_steps == std::vector<int64_t>{2, 3});
  // The automatic range (the store's, given) is held for every step, step 3's [3, 7] too.
  REQUIRE(renderer.ranges.size() == 3);
  for (const ScalarRange& r : renderer.ranges) {
    CHECK(r.lo == 2.0f);
    CHECK(r.hi == 5.0f);
  }
  CHECK(result.frames[0].bytes_read == 1002);
  CHECK(result.frames[1].bytes_read == 0);  // already held

  for (int frame = 0; frame < 3; ++frame) {
    const std::string exr = (dir / fmt::format("f.{:04d}.exr", frame)).string();
    const std::string png = (dir / fmt::format("f.{:04d}.png", frame)).string();
    REQUIRE(fs::exists(exr));
    REQUIRE(fs::exists(png));
    const LoadedImage image = read_image(exr);
    CHECK(image.width == 8);
    CHECK(image.height == 6);
    CHECK(image.metadata.step == options.schedule[frame]);
    CHECK(image.metadata.time == 0.5 * static_cast<double>(options.schedule[frame]));
    CHECK(image.metadata.has_camera);
    CHECK(image.metadata.world_to_camera[14] == Approx(5.0f));  // the eye 5 units back
    CHECK(image.at(3, 2, 0) == Approx(0.05f * options.schedule[frame]).epsilon(1e-3));
    CHECK(image.at(3, 2, 4) == static_cast<float>(options.schedule[frame]));  // Z
    const LoadedImage png_image = read_image(png);
    CHECK(png_image.at(0, 0, 3) == Approx(128.0f / 255.0f).margin(1e-6));  // straight alpha
  }
}

TEST_CASE("existing frames are kept unless forced", "[render_app]") {
  const fs::path dir = fresh_dir("loop_keep");
  Scene scene = tiny_scene();
  std::map<int64_t, int> loads;
  FrameLoopOptions options = options_for(dir, {1, 2});
  options.png = false;
  {
    DirectStepSource source = counting_source(loads);
    RecordingRenderer renderer;
    run_frame_loop(scene, options, source, renderer);
  }
  const std::string first = (dir / "f.0000.exr").string();
  const float before = read_image(first).at(0, 0, 0);
  fs::remove(dir / "f.0001.exr");
  {
    DirectStepSource direct = counting_source(loads);
    ScheduleRecorder source(direct);
    RecordingRenderer renderer;
    renderer.offset = 0.5f;  // a re-rendered frame would change
    const FrameLoopResult again = run_frame_loop(scene, options, source, renderer);
    CHECK(source.seen == std::vector<int64_t>{-1, 2});  // kept frames need no step
    CHECK(again.skipped == 1);
    CHECK(again.rendered == 1);  // only the missing one
    CHECK(again.frames[0].status == FrameStatus::skipped);
    CHECK(renderer.set_steps == std::vector<int64_t>{2});
    CHECK(read_image(first).at(0, 0, 0) == before);
  }
  {
    options.force = true;
    DirectStepSource source = counting_source(loads);
    RecordingRenderer renderer;
    renderer.offset = 0.5f;
    const FrameLoopResult forced = run_frame_loop(scene, options, source, renderer);
    CHECK(forced.rendered == 2);
    CHECK(read_image(first).at(0, 0, 0) == Approx(before + 0.5f).epsilon(1e-3));
  }
  // With --png both files must exist for a frame to be kept.
  options.force = false;
  options.png = true;
  DirectStepSource source = counting_source(loads);
  RecordingRenderer renderer;
  CHECK(run_frame_loop(scene, options, source, renderer).rendered == 2);
}

TEST_CASE("a frame whose step cannot be read fails alone: exit 5 and the stats list it",
          "[render_app]") {
  const fs::path dir = fresh_dir("loop_partial");
  Scene scene = tiny_scene();
  std::map<int64_t, int> loads;
  DirectStepSource source = counting_source(loads, {1});
  RecordingRenderer renderer;
  const FrameLoopOptions options = options_for(dir, {0, 1, 2, 1});
  const FrameLoopResult result = run_frame_loop(scene, options, source, renderer);
  CHECK(result.rendered == 2);
  CHECK(result.failed == 2);
  CHECK(result.exit_code() == ExitCode::partial);
  CHECK(result.frames[1].status == FrameStatus::failed);
  CHECK_THAT(result.frames[1].error, Catch::Contains("step_000001.chunk: checksum mismatch"));
  CHECK(result.frames[1].error_code == ExitCode::corrupt_store);
  CHECK_FALSE(fs::exists(dir / "f.0001.exr"));
  CHECK_FALSE(fs::exists(dir / "f.0001.png"));
  CHECK(fs::exists(dir / "f.0002.exr"));

  const std::string stats_path = (dir / "stats.json").string();
  write_frame_stats(stats_path, scene, options, result, "run.hvs");
  std::ifstream in(stats_path);
  const nlohmann::json stats = nlohmann::json::parse(in);
  CHECK(stats["failed"] == nlohmann::json::array({1, 3}));
  CHECK(stats["exit_code"] == 5);
  CHECK(stats["store"] == "run.hvs");
  CHECK(stats["method"] == "multi");
  CHECK(stats["range"] == nlohmann::json::array({0.0, 1.0}));
  REQUIRE(stats["frames"].size() == 4);
  CHECK(stats["frames"][0]["status"] == "rendered");
  CHECK(stats["frames"][0]["step"] == 0);
  CHECK(stats["frames"][0]["rays"] == 48);
  CHECK(stats["frames"][0]["nan_samples"] == 3);
  CHECK(stats["frames"][0]["render_ms"].get<double>() >= 0.0);
  CHECK(stats["frames"][2]["bytes_read"] == 1002);
  CHECK(stats["frames"][1]["status"] == "failed");
  CHECK(stats["frames"][1]["exit_code"] == 4);
  CHECK_THAT(stats["frames"][1]["error"].get<std::string>(), Catch::Contains("checksum"));
  CHECK(stats["totals"]["rendered"] == 2);
  CHECK(stats["totals"]["failed"] == 2);
  CHECK(stats["totals"]["bytes_read"] == 1000 + 1002);
  CHECK(stats["totals"]["nan_samples"] == 6);
  for (const auto& entry : fs::directory_iterator(dir))  // no temporary file left behind
    CHECK(entry.path().filename().string().find(".tmp-") == std::string::npos);
}

TEST_CASE("after a failed step the renderer is handed the re-read step again", "[render_app]") {
  // Frame 1's step cannot be read, so the source has dropped step 0's buffers; frame 2 shows
  // step 0 from a fresh read, and the renderer must not keep pointers into the old one.
  const fs::path dir = fresh_dir("loop_reacquire");
  Scene scene = tiny_scene();
  std::map<int64_t, int> loads;
  DirectStepSource source = counting_source(loads, {1});
  RecordingRenderer renderer;
  FrameLoopOptions options = options_for(dir, {0, 1, 0});
  const FrameLoopResult result = run_frame_loop(scene, options, source, renderer);
  CHECK(result.rendered == 2);
  CHECK(loads[0] == 2);
  CHECK(renderer.set_steps == std::vector<int64_t>{0, 0});
}

TEST_CASE("when no frame can be produced the run exits with the failure's code", "[render_app]") {
  const fs::path dir = fresh_dir("loop_all_fail");
  Scene scene = tiny_scene();
  std::map<int64_t, int> loads;
  DirectStepSource source = counting_source(loads, {0, 1});
  RecordingRenderer renderer;
  const FrameLoopResult result = run_frame_loop(scene, options_for(dir, {0, 1}), source, renderer);
  CHECK(result.failed == 2);
  CHECK(result.exit_code() == ExitCode::corrupt_store);
  CHECK(renderer.set_steps.empty());
}

// ---- hv-render end to end on a tiny store (tests/store_fixture.h) ----------------------------

#include "store/store_reader.h"
#include "store_fixture.h"

namespace {

using hv::test::ToolRun;

ToolRun run_render(const std::string& args) {
  return hv::test::run_tool("hv-render", args);
}

nlohmann::json read_json(const fs::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

}  // namespace

TEST_CASE("hv-render renders a store's steps to numbered EXR and PNG frames", "[render_app]") {
  const fs::path dir = fresh_dir("app_e2e");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 3, Codec::zstd);
  {
    std::ofstream scene(dir / "shot.toml");
    scene << "field = \"density\"\n[image]\nsize = [24, 16]\n[lighting]\nenabled = false\n"
             "[animation]\nframes = 4\nstep_mode = \"clamp\"\n";
  }
  const std::string common = store + " --scene " + (dir / "shot.toml").string() + " -o " +
                             (dir / "frames" / "f.%04d.exr").string() + " --png --progress never";
  const ToolRun run = run_render(common + " --steps 2,0 --stats " + (dir / "stats.json").string());
  INFO(run.output);
  REQUIRE(run.code == 0);
  // Steps 2, 0, then clamped on 0: frames 0..3 show steps 2, 0, 0, 0.
  const int64_t expected_steps[4] = {2, 0, 0, 0};
  for (int frame = 0; frame < 4; ++frame) {
    const fs::path exr = dir / "frames" / fmt::format("f.{:04d}.exr", frame);
    REQUIRE(fs::exists(exr));
    REQUIRE(fs::exists(dir / "frames" / fmt::format("f.{:04d}.png", frame)));
    const LoadedImage image = read_image(exr.string());
    CHECK(image.width == 24);
    CHECK(image.height == 16);
    CHECK(image.metadata.step == expected_steps[frame]);
    CHECK(image.metadata.time == 0.25 * double(expected_steps[frame]));
    size_t nan_values = 0;
    for (float v : image.pixels) nan_values += std::isnan(v) ? 1 : 0;
    CHECK(nan_values == 0);
  }
  CHECK_FALSE(fs::exists(dir / "frames" / "f.0004.exr"));
  const nlohmann::json stats = read_json(dir / "stats.json");
  CHECK(stats["field"] == "density");
  CHECK(stats["step_mode"] == "clamp");
  REQUIRE(stats["frames"].size() == 4);
  CHECK(stats["frames"][0]["step"] == 2);
  CHECK(stats["frames"][0]["bytes_read"].get<uint64_t>() > 0);
  CHECK(stats["frames"][2]["bytes_read"] == 0);  // step 0 still held from frame 1
  CHECK(stats["totals"]["rendered"] == 4);

  // Again without --force: every frame is kept.
  const ToolRun again =
      run_render(common + " --steps 2,0 --stats " + (dir / "again.json").string());
  CHECK(again.code == 0);
  CHECK(read_json(dir / "again.json")["totals"]["skipped"] == 4);
}

TEST_CASE("hv-render: a damaged step fails its frames only (exit 5, listed in the stats)",
          "[render_app]") {
  const fs::path dir = fresh_dir("app_partial");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 3, Codec::zstd);
  {
    // Flip bytes in the middle of step 1's chunk: its checksums no longer match.
    const std::string chunk = StoreReader::open(store).chunk_path(1);
    std::fstream f(chunk, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(chunk) / 2));
    const char junk[16] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
    f.write(junk, sizeof junk);
  }
  const ToolRun run =
      run_render(store + " --size 16x12 --steps 0-2 --progress never -o " +
                 (dir / "f.%02d.png").string() + " --stats " + (dir / "stats.json").string());
  INFO(run.output);
  CHECK(run.code == 5);
  CHECK_THAT(run.output, Catch::Contains("frame 1 (step 1) failed"));
  CHECK(fs::exists(dir / "f.00.png"));
  CHECK_FALSE(fs::exists(dir / "f.01.png"));
  CHECK(fs::exists(dir / "f.02.png"));
  const nlohmann::json stats = read_json(dir / "stats.json");
  CHECK(stats["failed"] == nlohmann::json::array({1}));
  CHECK(stats["frames"][1]["exit_code"] == 4);
  CHECK(stats["exit_code"] == 5);
}

TEST_CASE("hv-render usage errors exit 2 and name what is wrong", "[render_app]") {
  const fs::path dir = fresh_dir("app_usage");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 2, Codec::none);
  const std::string out = " -o " + (dir / "f.%04d.exr").string() + " --progress never";
  using Catch::Contains;
  ToolRun r = run_render(store + out + " --steps 0-5");
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("--steps 0-5: step 2 is not in the store (steps 0-1)"));
  r = run_render(store + out + " --frames 0-5");
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("--frames 0-5: the movie has frames 0-1 (2 frames)"));
  r = run_render(store + out + " --field vorticity");
  CHECK(r.code == 2);
  CHECK_THAT(r.output,
             Contains("field \"vorticity\" is not in the store (it has pressure, density)"));
  r = run_render(store + " -o " + (dir / "f.exr").string());
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("needs a frame-number conversion"));
  {
    std::ofstream bad(dir / "bad.toml");
    bad << "[camera]\nview_angle = 0\n";
  }
  r = run_render(store + out + " --scene " + (dir / "bad.toml").string());
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("bad.toml:2: camera.view_angle: 0 is out of range (0, 180)"));
  r = run_render(store);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("-o/--output is required"));
  r = run_render(store + out + " --size 0x4");
  CHECK(r.code == 2);
  r = run_render((dir / "missing.hvs").string() + out);
  CHECK(r.code == 2);
  CHECK_THAT(r.output, Contains("missing.hvs: no such store"));
  CHECK_FALSE(fs::exists(dir / "f.0000.exr"));
}
