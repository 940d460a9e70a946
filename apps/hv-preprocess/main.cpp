// hv-preprocess: Preprocess a hybrid-grid time series into a chunked store.
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/error.h"

int main(int argc, char** argv) {
  CLI::App app{"Preprocess a hybrid-grid time series into a chunked store", "hv-preprocess"};
  hv::CommonOptions common;
  hv::add_common_options(app, common);
  return hv::run_app(app, common, argc, argv, [&]() -> int {
    hv::fail(hv::ExitCode::runtime, "hv-preprocess: this tool's processing is not in this build");
  });
}
