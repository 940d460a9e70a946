// Output frames apart from store steps (--steps, --frames), and frames that know how they were
// made: the recipe and digest in every file, a rerun that keeps only frames whose digest
// matches and says why it renders the others, pieces of a movie that match one whole run.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "frame_loop_fixture.h"
#include "image/image_output.h"
#include "render/frame_digest.h"
#include "render/frame_loop.h"
#include "render/frame_plan.h"
#include "render/frame_range.h"
#include "store_fixture.h"
#include "tool_run.h"

using namespace hv;
namespace fs = std::filesystem;
using Catch::Contains;
using hv::test::fresh_dir;
using hv::test::run_tool;
using hv::test::ToolRun;

using hv::test::loop_options;
using hv::test::tiny_scene;

namespace {

// Paints every pixel from the step (red = step / 10) and counts its renders.
class StepPainter final : public FrameRenderer {
 public:
  void set_step(const StepView& step, const StepView*) override { step_ = step.value_min; }
  FrameImage render(const CameraView& camera, const RenderSettings&) override {
    ++renders;
    FrameImage image;
    image.width = camera.width;
    image.height = camera.height;
    image.rgba.assign(size_t(camera.width) * camera.height, Vec4f{0.1f * step_, 0, 0, 1});
    image.depth.assign(size_t(camera.width) * camera.height, 1.0f);
    return image;
  }
  int renders = 0;

 private:
  float step_ = 0;
};

DirectStepSource painted_steps() {
  return DirectStepSource([](int64_t step, uint64_t&) {
    StepArrays h;
    h.step_index = step;
    h.value_min = static_cast<float>(step);
    h.value_max = static_cast<float>(step) + 1.0f;
    return pack(h);
  });
}

FrameLoopOptions loop_into(const fs::path& dir, std::vector<int64_t> schedule) {
  FrameLoopOptions options = loop_options(dir, "f.%04d.exr", std::move(schedule));
  options.png = true;
  options.step_times = {0.0, 0.5, 1.0};
  options.step_data = {"aa", "bb", "cc"};
  options.store_identity = "store-1";
  options.field = "p";
  options.data_range = ScalarRange{0.0f, 2.0f};
  options.progress = "never";
  return options;
}

FrameLoopResult run(const Scene& scene, const FrameLoopOptions& options, int* renders = nullptr) {
  DirectStepSource source = painted_steps();
  StepPainter painter;
  FrameLoopResult result = run_frame_loop(scene, options, source, painter);
  if (renders) *renders = painter.renders;
  return result;
}

}  // namespace

TEST_CASE("the frames flag is one range of output frames; shards are contiguous blocks",
          "[render_app][frames]") {
  const FrameRange r = parse_frame_range("3-5", 10);
  CHECK(r.first == 3);
  CHECK(r.last == 5);
  CHECK(r.count() == 3);
  CHECK(parse_frame_range("7", 10).count() == 1);
  CHECK(parse_frame_range("4-", 10).last == 9);
  using Catch::StartsWith;
  CHECK_THROWS_WITH(parse_frame_range("5-2", 10), StartsWith("--frames 5-2: the range runs"));
  CHECK_THROWS_WITH(parse_frame_range("8-12", 10), Contains("the movie has frames 0-9"));
  CHECK_THROWS_WITH(parse_frame_range("1,4", 10), Contains("--steps"));
  CHECK_THROWS_WITH(parse_frame_range("x", 10), Contains("expected A-B"));
}

TEST_CASE("a rerun keeps frames whose digest matches and re-renders the others, saying why",
          "[render_app][digest]") {
  const fs::path dir = fresh_dir("digest_rerun");
  Scene scene = tiny_scene();
  const FrameLoopOptions options = loop_into(dir, {0, 1, 2, 0});
  int renders = 0;
  FrameLoopResult first = run(scene, options, &renders);
  REQUIRE(first.rendered == 4);
  // Both files carry the recipe and its digest.
  const ImageText exr = read_image_text((dir / "f.0001.exr").string());
  const ImageText png = read_image_text((dir / "f.0001.png").string());
  REQUIRE(exr.count(kDigestKey) == 1);
  CHECK(exr.at(kDigestKey).size() == 16);
  CHECK(png.at(kDigestKey) == exr.at(kDigestKey));
  const nlohmann::json recipe = nlohmann::json::parse(exr.at(kRecipeKey));
  CHECK(recipe["step"]["index"] == 1);
  CHECK(recipe["step"]["data"] == "bb");
  CHECK(recipe_digest(recipe) == exr.at(kDigestKey));
  // Frames 0 and 3 show step 0 from the same fixed camera: the same pixels, the same digest.
  CHECK(first.frames[0].digest == first.frames[3].digest);
  CHECK(first.frames[0].digest != first.frames[1].digest);

  // Nothing changed: every frame is kept, nothing is rendered.
  FrameLoopResult again = run(scene, options, &renders);
  CHECK(again.skipped == 4);
  CHECK(renders == 0);

  // Another size: every frame is made again, and the plan says what changed.
  scene.width = 10;
  const RunPlan plan = plan_frames(scene, options);
  for (const FramePlan& p : plan.frames) {
    CHECK(p.decision == FrameDecision::changed);
    CHECK(p.changed == std::vector<std::string>{"camera", "image.size"});
  }
  CHECK_THAT(describe_plan(plan.frames),
             Contains("4 frames (0-3): 0 kept, 4 to render: 4 made with other settings (camera, "
                      "image.size)"));
  FrameLoopResult resized = run(scene, options, &renders);
  CHECK(resized.rendered == 4);
  CHECK(renders == 4);
  CHECK(read_image((dir / "f.0002.exr").string()).width == 10);
  CHECK(resized.frames[0].reason == "changed: camera, image.size");

  // Other data for one step (its chunk's checksum): only the frames showing it.
  FrameLoopOptions new_data = options;
  new_data.step_data[0] = "a2";
  FrameLoopResult redone = run(scene, new_data, &renders);
  CHECK(redone.rendered == 2);  // frames 0 and 3 show step 0
  CHECK(redone.frames[0].reason == "changed: step.data");
  CHECK(redone.frames[1].status == FrameStatus::skipped);

  // A file without a digest (an older hv) is rendered again; so is a missing one.
  fs::remove(dir / "f.0001.png");
  std::vector<float> rgba(10 * 6 * 4, 0.0f);
  write_png((dir / "f.0002.png").string(), 10, 6, rgba);
  const RunPlan mixed = plan_frames(scene, new_data);
  CHECK(mixed.frames[0].decision == FrameDecision::keep);
  CHECK(mixed.frames[1].decision == FrameDecision::missing);
  CHECK(mixed.frames[2].decision == FrameDecision::unmarked);
  CHECK_THAT(describe_plan(mixed.frames),
             Contains("2 kept, 2 to render: 1 missing, 1 without a digest"));
  // --force renders everything.
  new_data.force = true;
  CHECK(run(scene, new_data).rendered == 4);
}

TEST_CASE("what does not change pixels stays out of the digest", "[render_app][digest]") {
  const fs::path dir = fresh_dir("digest_invariant");
  Scene scene = tiny_scene();
  FrameLoopOptions options = loop_into(dir, {0, 1, 2});
  const RunPlan base = plan_frames(scene, options);
  // A longer movie, another frame rate with a fixed camera, another scene file name, a PNG
  // only: frame 1 is the same frame.
  Scene longer = scene;
  longer.frame_count = 30;
  longer.source = "other.toml";
  longer.frame_rate = 60;
  options.schedule = {0, 1, 2, 0, 1, 2};
  options.png = false;
  CHECK(plan_frames(longer, options).frames[1].digest == base.frames[1].digest);
  // Each of these does change it.
  auto digest_with = [&](auto change) {
    Scene s = scene;
    FrameLoopOptions o = loop_into(dir, {0, 1, 2});
    change(s, o);
    return plan_frames(s, o).frames[1].digest;
  };
  const std::string d = base.frames[1].digest;
  CHECK(digest_with([](Scene& s, FrameLoopOptions&) { s.lighting.ambient = 0.5f; }) != d);
  CHECK(digest_with([](Scene& s, FrameLoopOptions&) { s.method = Method::single_pass; }) != d);
  CHECK(digest_with([](Scene& s, FrameLoopOptions&) {
          s.transfer_function.opacity = {{0, 0}, {1, 0.5f}};
        }) != d);
  CHECK(digest_with([](Scene&, FrameLoopOptions& o) { o.data_range = ScalarRange{0, 3}; }) != d);
  CHECK(digest_with([](Scene&, FrameLoopOptions& o) { o.field = "q"; }) != d);
  CHECK(digest_with([](Scene&, FrameLoopOptions& o) { o.renderer = "cuda"; }) != d);
  CHECK(digest_with([](Scene&, FrameLoopOptions& o) { o.store_identity = "store-2"; }) != d);
  CHECK(digest_with([](Scene& s, FrameLoopOptions&) { s.annotations.color_bar = true; }) != d);
  CHECK(digest_with([](Scene& s, FrameLoopOptions&) { s.background = {0, 0, 0, 1}; }) != d);
}

TEST_CASE("recipe differences name the parts that changed", "[render_app][digest]") {
  const nlohmann::json a = {
      {"hv", "0.1"}, {"image", {{"size", {8, 6}}, {"background", 0}}}, {"camera", {{"origin", 1}}}};
  nlohmann::json b = a;
  CHECK(recipe_differences(a, b).empty());
  b["image"]["size"] = {9, 6};
  b["camera"]["origin"] = 2;
  b["hv"] = "0.2";
  CHECK(recipe_differences(a, b) == std::vector<std::string>{"camera", "hv", "image.size"});
  b.erase("camera");
  CHECK(recipe_differences(a, b) == std::vector<std::string>{"hv", "image.size", "camera"});
}

// ---- hv-render end to end on the fixture store ------------------------------------------------

TEST_CASE("hv-render --frames 3-5 writes exactly frames 3, 4 and 5", "[render_app][frames]") {
  const fs::path dir = fresh_dir("frames_range");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 3, Codec::none);
  const fs::path frames = dir / "frames";
  const std::string args = store + " --size 12x8 --set animation.frames=8 --progress never -o " +
                           (frames / "f.%04d.png").string();
  const ToolRun run = run_tool("hv-render", args + " --frames 3-5");
  INFO(run.output);
  REQUIRE(run.code == 0);
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(frames)) names.push_back(entry.path().filename());
  std::sort(names.begin(), names.end());
  CHECK(names == std::vector<std::string>{"f.0003.png", "f.0004.png", "f.0005.png"});
  // Frame i shows step i mod 3 of the movie, whatever the range.
  CHECK(nlohmann::json::parse(
            read_image_text((frames / "f.0004.png").string()).at(kRecipeKey))["step"]["index"] ==
        1);
}

TEST_CASE("pieces of a movie rendered apart equal one whole run, and repeats stay",
          "[render_app][frames]") {
  const fs::path dir = fresh_dir("frames_pieces");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 3, Codec::none);
  // Steps 2, 0, 0, 1: a repeated step is a frame of its own.
  const std::string common = store + " --size 16x12 --steps 2,0,0,1 --progress never";
  const ToolRun whole = run_tool("hv-render", common + " -o " + (dir / "w.%02d.exr").string());
  REQUIRE(whole.code == 0);
  const ToolRun a =
      run_tool("hv-render", common + " --frames 0-1 -o " + (dir / "p.%02d.exr").string());
  const ToolRun b =
      run_tool("hv-render", common + " --frames 2- -o " + (dir / "p.%02d.exr").string());
  REQUIRE(a.code == 0);
  REQUIRE(b.code == 0);
  const int64_t steps[4] = {2, 0, 0, 1};
  for (int f = 0; f < 4; ++f) {
    INFO("frame " << f);
    const LoadedImage w = read_image((dir / fmt::format("w.{:02d}.exr", f)).string());
    const LoadedImage p = read_image((dir / fmt::format("p.{:02d}.exr", f)).string());
    CHECK(w.metadata.step == steps[f]);
    CHECK(w.pixels == p.pixels);
    CHECK(w.metadata.text.at(kDigestKey) == p.metadata.text.at(kDigestKey));
  }
  CHECK_FALSE(fs::exists(dir / "w.04.exr"));
  // The whole run again keeps all four; the log says so.
  const ToolRun again = run_tool("hv-render", common + " -o " + (dir / "p.%02d.exr").string());
  CHECK_THAT(again.output, Contains("4 frames (0-3): 4 kept, 0 to render"));
  // Another size re-renders each, and says why.
  const ToolRun resized =
      run_tool("hv-render", store + " --size 20x12 --steps 2,0,0,1 --progress never -o " +
                                (dir / "p.%02d.exr").string());
  CHECK_THAT(resized.output,
             Contains("0 kept, 4 to render: 4 made with other settings (camera, image.size)"));
  CHECK_THAT(resized.output, Contains("4 rendered, 0 kept"));
}
