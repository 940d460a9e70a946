#include "core/cli.h"

#include <cstdio>
#include <exception>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/suggest.h"
#include "hv_version.h"

namespace hv {

void add_common_options(CLI::App& app, CommonOptions& options) {
  app.set_version_flag("--version", std::string(app.get_name()) + " (hv) " + HV_VERSION_STRING +
                                        " (CUDA backend: " + HV_HAVE_CUDA_BUILD + ")");
  app.add_flag("-v,--verbose", options.verbosity, "More log output (-vv for trace)");
  app.add_flag("-q,--quiet", options.quiet,
               "Only warnings and errors (no progress display unless --progress always)");
  app.add_option("--log-file", options.log_file, "Also write the full log to this file");
  app.add_option("--progress", options.progress,
                 "Progress display: auto (a bar on a terminal), always, never")
      ->check(CLI::IsMember({"auto", "always", "never"}));
  app.add_option("-j,--threads", options.threads, "Worker threads (0: all cores)")
      ->check(CLI::Range(0, 4096));
}

std::vector<std::string> option_names(const CLI::App& app) {
  std::vector<std::string> names;
  for (const CLI::Option* option : app.get_options()) {
    for (const std::string& name : option->get_lnames()) names.push_back("--" + name);
    for (const std::string& name : option->get_snames()) names.push_back("-" + name);
  }
  return names;
}

std::string parse_error_message(const CLI::App& app, const CLI::ParseError& error) {
  // CLI11 names an ExtrasError after the app, not the class: tell it by its exit code.
  if (error.get_exit_code() != static_cast<int>(CLI::ExitCodes::ExtrasError)) return error.what();
  // Unknown flags first, each with the nearest known one; then stray arguments.
  const std::vector<std::string> known = option_names(app);
  std::string flags, strays;
  for (const std::string& arg : app.remaining()) {
    if (arg.size() > 1 && arg[0] == '-') {
      const std::string name = arg.substr(0, arg.find('='));
      flags += (flags.empty() ? "" : ", ") + name + did_you_mean(name, known);
    } else {
      strays += (strays.empty() ? "" : " ") + ("'" + arg + "'");
    }
  }
  if (!flags.empty()) return "unknown option " + flags;
  if (!strays.empty()) return "unexpected argument " + strays;
  return error.what();
}

int run_app(CLI::App& app, CommonOptions& options, int argc, char** argv,
            const std::function<int()>& body) {
  const std::string tool = app.get_name();
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "%s: error: %s\nRun '%s --help' for the options.\n", tool.c_str(),
                 parse_error_message(app, e).c_str(), tool.c_str());
    return static_cast<int>(ExitCode::usage);
  }
  // -q means warnings and errors only: a progress display is asked for explicitly or not shown.
  if (options.quiet && options.progress == "auto") options.progress = "never";
  try {
    setup_logging({options.verbosity, options.quiet, options.log_file});
    set_thread_count(options.threads);
    return body();
  } catch (const Error& e) {
    std::fprintf(stderr, "%s: error: %s\n", tool.c_str(), e.what());
    if (spdlog::default_logger()) spdlog::default_logger()->flush();
    return static_cast<int>(e.code());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", tool.c_str(), e.what());
    return static_cast<int>(ExitCode::runtime);
  }
}

}  // namespace hv
