// What every hv tool shares on its command line: -v/-q, --log-file, --progress, -j,
// --version, and one place that maps errors to the exit codes of DESIGN.md.
#pragma once

#include <functional>
#include <string>

#include <CLI/CLI.hpp>

#include "core/progress.h"

namespace hv {

struct CommonOptions {
  int verbosity = 0;
  bool quiet = false;
  std::string log_file;
  std::string progress = "auto";
  int threads = 0;  // 0: all cores

  ProgressMode progress_mode() const { return parse_progress_mode(progress); }
};

// Adds the shared flags to `app` (and the --version flag with the tool's name).
void add_common_options(CLI::App& app, CommonOptions& options);

// Parses argv, sets up logging and the thread pool, runs `body`, and returns the exit code:
// 0 on success and for --help/--version, 2 for a usage error (CLI11's message), the code of an
// hv::Error, 1 for anything else. `body` returns the code of a run that finished (0 or 5).
int run_app(CLI::App& app, CommonOptions& options, int argc, char** argv,
            const std::function<int()>& body);

}  // namespace hv
