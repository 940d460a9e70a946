#include "core/cli.h"

#include <cstdio>
#include <exception>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "core/log.h"
#include "core/parallel.h"
#include "hv_version.h"

namespace hv {

void add_common_options(CLI::App& app, CommonOptions& options) {
  app.set_version_flag("--version", std::string(app.get_name()) + " (hv) " + HV_VERSION_STRING +
                                        " (CUDA backend: " + HV_HAVE_CUDA_BUILD + ")");
  app.add_flag("-v,--verbose", options.verbosity, "More log output (-vv for trace)");
  app.add_flag("-q,--quiet", options.quiet, "Only warnings and errors");
  app.add_option("--log-file", options.log_file, "Also write the full log to this file");
  app.add_option("--progress", options.progress,
                 "Progress display: auto (a bar on a terminal), always, never")
      ->check(CLI::IsMember({"auto", "always", "never"}));
  app.add_option("-j,--threads", options.threads, "Worker threads (0: all cores)")
      ->check(CLI::Range(0, 4096));
}

int run_app(CLI::App& app, CommonOptions& options, int argc, char** argv,
            const std::function<int()>& body) {
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints CLI11's message
    return static_cast<int>(ExitCode::usage);
  }
  try {
    setup_logging({options.verbosity, options.quiet, options.log_file});
    set_thread_count(options.threads);
    return body();
  } catch (const Error& e) {
    std::fprintf(stderr, "%s: error: %s\n", app.get_name().c_str(), e.what());
    if (spdlog::default_logger()) spdlog::default_logger()->flush();
    return static_cast<int>(e.code());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", app.get_name().c_str(), e.what());
    return static_cast<int>(ExitCode::runtime);
  }
}

}  // namespace hv
