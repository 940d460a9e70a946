// Logging through spdlog: one stderr sink (coloured on a terminal unless NO_COLOR is set) and
// an optional file sink. Levels: default info; -v debug, -vv trace; -q warnings only;
// SPDLOG_LEVEL in the environment overrides all of these.
#pragma once

#include <string>

#include <spdlog/spdlog.h>

namespace hv {

struct LogOptions {
  int verbosity = 0;  // count of -v
  bool quiet = false;
  std::string log_file;  // empty: none
};

void setup_logging(const LogOptions& options);

// True when colour may be used on stderr: a terminal and NO_COLOR unset or empty.
bool stderr_supports_color();

}  // namespace hv
