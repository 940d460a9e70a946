// hv-synth: Write a synthetic hybrid-grid time series (a rotating turbine).
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"Write a synthetic hybrid-grid time series (a rotating turbine)", "hv-synth"};
  hv::CommonOptions common;
  hv::add_common_options(app, common);
  return hv::run_app(app, common, argc, argv, [&]() -> int {
    hv::fail(hv::ExitCode::runtime, "hv-synth: this tool's processing is not in this build");
  });
}
