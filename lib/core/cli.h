// What every hv tool shares on its command line: -v/-q, --log-file, --progress, -j,
// --version, and one place that maps errors to the exit codes of DESIGN.md and words them the
// same way in every tool: "TOOL: error: MESSAGE", where a usage error names the flag, an
// unknown flag gets the nearest known one ("did you mean --scene?"), and -q leaves warnings and
// errors only (no progress display unless --progress always asks for it).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "core/progress.h"

namespace hv {

struct CommonOptions {
  int verbosity = 0;
  bool quiet = false;
  std::string log_file;
  std::string progress = "auto";  // after run_app's parse: "never" under -q unless "always"
  int threads = 0;                // 0: all cores

  ProgressMode progress_mode() const { return parse_progress_mode(progress); }
};

// Adds the shared flags to `app` (and the --version flag with the tool's name).
void add_common_options(CLI::App& app, CommonOptions& options);

// Parses argv, sets up logging and the thread pool, runs `body`, and returns the exit code:
// 0 on success and for --help/--version, 2 for a usage error, the code of an hv::Error, 1 for
// anything else. `body` returns the code of a run that finished (0 or 5).
int run_app(CLI::App& app, CommonOptions& options, int argc, char** argv,
            const std::function<int()>& body);

// The message run_app prints for a command-line parse error, without the "TOOL: error: "
// prefix: unknown flags with the nearest known one, CLI11's own text otherwise.
std::string parse_error_message(const CLI::App& app, const CLI::ParseError& error);

// Every flag `app` knows ("--scene", "-o", ...), for suggestions.
std::vector<std::string> option_names(const CLI::App& app);

}  // namespace hv
