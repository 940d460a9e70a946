// cmake --install puts the tools, the colour map presets and the example scenes under a prefix,
// and the installed hv-render runs from there.
#include <cstdlib>
#include <filesystem>
#include <string>

#include <catch2/catch.hpp>

#include "tool_run.h"

namespace fs = std::filesystem;

TEST_CASE("cmake --install installs the tools, presets and scenes", "[install]") {
  const fs::path prefix = hv::test::fresh_dir("install_prefix");
  const std::string command = std::string("cmake --install ") + HV_TEST_BINARY_DIR + " --prefix " +
                              prefix.string() + " > " + (prefix / "install.log").string() + " 2>&1";
  REQUIRE(std::system(command.c_str()) == 0);
  for (const char* tool : {"hv-synth", "hv-preprocess", "hv-render", "hv-inspect"}) {
    INFO(tool);
    CHECK(fs::exists(prefix / "bin" / tool));
  }
  const fs::path share = prefix / "share" / "hv" / "configs";
  CHECK(fs::exists(share / "colormaps" / "paraview_presets.json"));
  CHECK(fs::exists(share / "colormaps" / "hv_presets.json"));
  CHECK(fs::exists(share / "turbine_orbit.toml"));
  // The installed binary, not the build's: run it by its path.
  const std::string installed = (prefix / "bin" / "hv-render").string() + " --version > /dev/null";
  CHECK(std::system(installed.c_str()) == 0);
}
