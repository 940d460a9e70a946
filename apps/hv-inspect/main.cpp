// hv-inspect: Show what an hv store holds and whether it is intact.
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"Show what an hv store holds and whether it is intact", "hv-inspect"};
  hv::CommonOptions common;
  hv::add_common_options(app, common);
  return hv::run_app(app, common, argc, argv, [&]() -> int {
    hv::fail(hv::ExitCode::runtime, "hv-inspect: this tool's processing is not in this build");
  });
}
