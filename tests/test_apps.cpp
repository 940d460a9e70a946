// The four tools answer --help and --version, and a usage error exits 2.
#include <cstdlib>
#include <string>

#include <catch2/catch.hpp>

#include "skip.h"
#include "tool_run.h"

using hv::test::run_tool;
using hv::test::ToolRun;

TEST_CASE("every tool answers --help, --version and usage errors", "[apps]") {
  for (const char* tool : {"hv-preprocess", "hv-render", "hv-inspect", "hv-synth"}) {
    INFO(tool);
    const ToolRun help = run_tool(tool, "--help");
    CHECK(help.code == 0);
    CHECK(help.output.find("--log-file") != std::string::npos);
    const ToolRun version = run_tool(tool, "--version");
    CHECK(version.code == 0);
    CHECK(version.output.find(std::string(tool) + " (hv) ") != std::string::npos);
    const ToolRun bad = run_tool(tool, "--no-such-flag");
    CHECK(bad.code == 2);
    CHECK(bad.output.find("--no-such-flag") != std::string::npos);
  }
}

TEST_CASE("hv-render --device cuda without a GPU is a clear runtime error", "[apps][cuda]") {
  // On a GPU machine this case has nothing to check: the [cuda] runner covers the backend.
  if (std::system("nvidia-smi -L > /dev/null 2>&1") == 0)
    return hv::test::skip("a GPU is here; the [cuda] runner covers the backend");
  const ToolRun run =
      run_tool("hv-render", "no-such-store.hvs -o /tmp/hv_no_frames/f.%04d.png --device cuda");
  CHECK(run.code != 0);
  CHECK((run.output.find("no usable CUDA device") != std::string::npos ||
         run.output.find("no CUDA backend") != std::string::npos));
  CHECK(run.output.find("no-such-store.hvs") == std::string::npos);  // failed before reading
}
