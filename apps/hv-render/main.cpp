// hv-render: Volume-render frames from an hv store.
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"Volume-render frames from an hv store", "hv-render"};
  hv::CommonOptions common;
  hv::add_common_options(app, common);
  return hv::run_app(app, common, argc, argv, [&]() -> int {
    hv::fail(hv::ExitCode::runtime, "hv-render: this tool's processing is not in this build");
  });
}
