// Every scene shipped in configs/ renders on the demo's store (hv-synth's tiny turbine, two
// steps), and the defaults without a scene show structure rather than an opaque box.
#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <unistd.h>
#include <catch2/catch.hpp>

#include "image/image_output.h"
#include "tool_run.h"

namespace fs = std::filesystem;
using hv::test::run_tool;
using hv::test::ToolRun;

namespace {

// The demo store, made once per process (ctest runs the test cases of this file in parallel
// processes: each makes its own).
std::string demo_store() {
  static std::string store;
  if (!store.empty()) return store;
  const fs::path dir = hv::test::fresh_dir("configs_demo_" + std::to_string(::getpid()));
  const ToolRun synth = run_tool("hv-synth",
                                 "--case turbine --size tiny --steps 2 --progress "
                                 "never -q -o " +
                                     (dir / "series").string());
  REQUIRE(synth.code == 0);
  const ToolRun pre =
      run_tool("hv-preprocess", (dir / "series" / "series.pvd").string() + " -o " +
                                    (dir / "run.hvs").string() + " --progress never -q");
  INFO(pre.output);
  REQUIRE(pre.code == 0);
  store = (dir / "run.hvs").string();
  return store;
}

}  // namespace

TEST_CASE("every scene in configs/ renders on the demo store", "[configs][apps]") {
  const std::string store = demo_store();
  const fs::path out = hv::test::fresh_dir("configs_render");
  std::vector<fs::path> scenes;
  for (const auto& entry : fs::directory_iterator(fs::path(HV_SOURCE_DIR) / "configs"))
    if (entry.path().extension() == ".toml") scenes.push_back(entry.path());
  std::sort(scenes.begin(), scenes.end());
  REQUIRE(scenes.size() >= 3);
  for (const fs::path& scene : scenes) {
    INFO(scene.filename().string());
    const std::string name = scene.stem().string();
    // Small and one frame: what is checked is that the scene is valid for the store.
    const ToolRun run = run_tool("hv-render", store + " --scene " + scene.string() +
                                                  " --set image.size=[48,32] --frames 0 "
                                                  "--progress never -o " +
                                                  (out / (name + ".%04d.png")).string());
    INFO(run.output);
    REQUIRE(run.code == 0);
    const hv::LoadedImage image = hv::read_image((out / (name + ".0000.png")).string());
    CHECK(image.width == 48);
    size_t covered = 0;
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) covered += image.at(x, y, 3) > 0.05f ? 1 : 0;
    CHECK(covered > 0);
  }
}

TEST_CASE("without a scene the frame shows structure, not an opaque box", "[configs][apps]") {
  const std::string store = demo_store();
  const fs::path out = hv::test::fresh_dir("configs_default");
  for (const char* field : {"pressure", "vorticity_magnitude"}) {
    INFO(field);
    const std::string pattern = (out / (std::string(field) + ".%04d.png")).string();
    const ToolRun run =
        run_tool("hv-render", store + " --field " + field +
                                  " --size 64x48 --frames 0 --progress never -o " + pattern);
    INFO(run.output);
    REQUIRE(run.code == 0);
    const hv::LoadedImage image =
        hv::read_image((out / (std::string(field) + ".0000.png")).string());
    size_t opaque = 0, seen = 0;
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) {
        const float a = image.at(x, y, 3);
        opaque += a > 0.97f ? 1 : 0;
        seen += a > 0.05f ? 1 : 0;
      }
    const size_t pixels = size_t(image.width) * image.height;
    CHECK(seen > pixels / 20);        // something shows
    CHECK(opaque < pixels * 4 / 10);  // and the data are not one opaque block
  }
}
