#include "core/error.h"

namespace hv {

const char* exit_code_name(ExitCode code) {
  switch (code) {
    case ExitCode::ok:
      return "ok";
    case ExitCode::runtime:
      return "runtime failure";
    case ExitCode::usage:
      return "usage error";
    case ExitCode::invalid_input:
      return "invalid input data";
    case ExitCode::corrupt_store:
      return "corrupt store";
    case ExitCode::partial:
      return "partial result";
    case ExitCode::interrupted:
      return "interrupted (SIGINT)";
    case ExitCode::terminated:
      return "terminated (SIGTERM)";
  }
  return "unknown";
}

void check_failed(const char* expr, const char* file, int line, const std::string& what) {
  std::string message = fmt::format("internal check failed: {} ({}:{})", expr, file, line);
  if (!what.empty()) message += ": " + what;
  throw Error(ExitCode::runtime, message);
}

}  // namespace hv
