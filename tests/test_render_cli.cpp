// hv-render's movie maker's flags end to end on the fixture store: --dry-run (plans, renders
// nothing), --preview (small, beside the real frames), --set and --range on the command line,
// the automatic camera framing what the transfer function shows.
#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "image/image_output.h"
#include "render/auto_framing.h"
#include "render/frame_digest.h"
#include "render/scene.h"
#include "store/host_step.h"
#include "store/store_reader.h"
#include "store_fixture.h"
#include "tool_run.h"

using namespace hv;
namespace fs = std::filesystem;
using Catch::Contains;
using hv::test::fresh_dir;
using hv::test::run_tool;
using hv::test::ToolRun;

namespace {

nlohmann::json recipe_of(const fs::path& file) {
  return nlohmann::json::parse(read_image_text(file.string()).at(kRecipeKey));
}

size_t file_count(const fs::path& dir) {
  if (!fs::exists(dir)) return 0;
  size_t n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file() ? 1 : 0;
  return n;
}

}  // namespace

TEST_CASE("hv-render --dry-run prints the plan and renders nothing", "[render_app][dry_run]") {
  const fs::path dir = fresh_dir("dry_run");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 3, Codec::zstd);
  const ToolRun run = run_tool("hv-render", store +
                                                " --size 32x24 --steps 0,1,2 --set "
                                                "animation.frames=7 --set "
                                                "animation.step_mode=\"clamp\" --frames 2-6 "
                                                "--dry-run -o " +
                                                (dir / "frames" / "f.%04d.png").string());
  INFO(run.output);
  REQUIRE(run.code == 0);
  CHECK_THAT(run.output, Contains("[image]\nsize = [32, 24]"));  // the resolved scene
  CHECK_THAT(run.output, Contains("step_mode = \"clamp\""));
  CHECK_THAT(run.output, Contains("# movie: 7 frames at 24 fps"));
  CHECK_THAT(run.output, Contains("5 of them rendered now (2-6)"));
  CHECK_THAT(run.output, Contains("#   frames 0-2: steps 0-2\n#   frames 3-6: step 2 held"));
  CHECK_THAT(run.output, Contains("5 frames (2-6): 0 kept, 5 to render: 5 missing"));
  CHECK_THAT(run.output, Contains("# reads: 1 steps"));  // frames 2-6 all show step 2
  CHECK_THAT(run.output, Contains("# estimate: "));
  CHECK(file_count(dir / "frames") == 0);
  // The printed scene renders: it is a valid scene file.
  // (the output holds the log lines too: the scene starts at its heading comment)
  const size_t start = run.output.find("# <defaults>, resolved");
  REQUIRE(start != std::string::npos);
  const std::string printed =
      run.output.substr(start, run.output.find("\n# movie:", start) - start);
  std::ofstream(dir / "printed.toml") << printed;
  const ToolRun again =
      run_tool("hv-render", store + " --scene " + (dir / "printed.toml").string() +
                                " --frames 0 --progress never -o " + (dir / "p.%04d.png").string());
  INFO(again.output);
  CHECK(again.code == 0);
}

TEST_CASE("hv-render --preview renders small frames beside the real ones",
          "[render_app][preview]") {
  const fs::path dir = fresh_dir("preview");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 2, Codec::none);
  const ToolRun run =
      run_tool("hv-render", store + " --size 128x96 --preview --progress never -o " +
                                (dir / "f.%04d.png").string());
  INFO(run.output);
  REQUIRE(run.code == 0);
  CHECK_FALSE(fs::exists(dir / "f.0000.png"));
  REQUIRE(fs::exists(dir / "f.0000.preview.png"));
  const LoadedImage preview = read_image((dir / "f.0000.preview.png").string());
  CHECK(preview.width == 32);
  CHECK(preview.height == 24);
  const nlohmann::json recipe = recipe_of(dir / "f.0000.preview.png");
  CHECK(recipe["sampling"]["fine_samples_per_voxel"] == 1.0);  // half of 2
}

TEST_CASE("the set and range flags on the command line reach the frames", "[render_app][set]") {
  const fs::path dir = fresh_dir("set_range");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 2, Codec::none);
  const ToolRun run = run_tool(
      "hv-render", store +
                       " --set image.size=[20,10] --set transfer_function.colormap_name=Turbo "
                       "--range 0.25,0.5 --progress never -o " +
                       (dir / "f.%04d.exr").string() + " --stats " + (dir / "stats.json").string());
  INFO(run.output);
  REQUIRE(run.code == 0);
  const LoadedImage image = read_image((dir / "f.0001.exr").string());
  CHECK(image.width == 20);
  const nlohmann::json recipe = recipe_of(dir / "f.0001.exr");
  CHECK(recipe["transfer_function"]["range"] == nlohmann::json::array({0.25, 0.5}));
  CHECK(recipe["transfer_function"]["colors"].size() == 256);  // Turbo's points
  const ToolRun bad = run_tool(
      "hv-render", store + " --set image.sise=[20,10] -o " + (dir / "g.%04d.exr").string());
  CHECK(bad.code == 2);
  CHECK_THAT(bad.output, Contains("hv-render: error: --set image.sise=[20,10]: image.sise: "
                                  "unknown key (did you mean size?)"));
}

TEST_CASE("the automatic range is the store's percentiles, and says so", "[render_app][range]") {
  const fs::path dir = fresh_dir("auto_range");
  const std::string store = (dir / "run.hvs").string();
  test::write_fixture_store(store, 2, Codec::none);
  const ToolRun run = run_tool("hv-render", store + " --size 8x6 --progress never -o " +
                                                (dir / "f.%04d.png").string() + " --stats " +
                                                (dir / "s.json").string());
  REQUIRE(run.code == 0);
  CHECK_THAT(run.output, Contains("the 0.5-99.5 percentiles of pressure over every step"));
  std::ifstream in(dir / "s.json");
  const nlohmann::json stats = nlohmann::json::parse(in);
  const auto q = StoreReader::open(store).value_quantiles(0, 0.005, 0.995);
  REQUIRE(q);
  CHECK(stats["range"][0].get<float>() == q->first);
  CHECK(stats["range"][1].get<float>() == q->second);
}

TEST_CASE("the automatic camera frames what the transfer function shows", "[render_app][framing]") {
  // An AMR patch over [0, 10]^3 whose values are 1 inside [6, 8]^3 and 0 elsewhere, a small
  // near-body block at the origin.
  StepArrays step;
  AmrPatchView patch{};
  patch.origin = Vec3f{0, 0, 0};
  patch.spacing = Vec3f{0.5f, 0.5f, 0.5f};
  patch.dims[0] = patch.dims[1] = patch.dims[2] = 21;
  patch.bounds.lo = Vec3f{0, 0, 0};
  patch.bounds.hi = Vec3f{10, 10, 10};
  step.patches = {patch};
  for (int k = 0; k < 21; ++k)
    for (int j = 0; j < 21; ++j)
      for (int i = 0; i < 21; ++i) {
        const bool inside = i >= 12 && i <= 16 && j >= 12 && j <= 16 && k >= 12 && k <= 16;
        step.amr_values.push_back(inside ? 1.0f : 0.0f);
      }
  step.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  step.vertex_values = {0, 0, 0, 0};
  step.domain.extend(Vec3f{0, 0, 0});
  step.domain.extend(Vec3f{10, 10, 10});
  const HostStep host = pack(step);
  Scene scene;  // the default transfer function: nothing at 0, opaque towards 1
  const RenderSettings settings = scene.render_settings({0.0f, 1.0f}, step.domain);
  const Box3f visible = visible_box(host.view(), settings);
  REQUIRE_FALSE(visible.empty());
  CHECK(visible.lo.x == Approx(6.0f).margin(0.2f));
  CHECK(visible.hi.z == Approx(8.0f).margin(0.2f));
  const Box3f body = near_body_box(host.view());
  CHECK(body.hi.x == 1.0f);
  CHECK(framing_box(Framing::near_body, host.view(), settings, step.domain).hi.y == 1.0f);
  CHECK(framing_box(Framing::domain, host.view(), settings, step.domain).hi.x == 10.0f);
  // Nothing visible: the near-body blocks.
  Scene hidden;
  hidden.transfer_function.opacity = {{0, 0}, {1, 0}};
  CHECK(framing_box(Framing::visible, host.view(),
                    hidden.render_settings({0.0f, 1.0f}, step.domain), step.domain)
            .hi.x == 1.0f);
  // The camera looks at the visible box's centre.
  const CameraView view = scene.camera_view(0, visible);
  const Vec3f to_centre = normalize(visible.center() - view.origin);
  CHECK(dot(to_centre, view.forward) == Approx(1.0f).margin(1e-5));
}
