#include "core/log.h"

#include <unistd.h>

#include <cstdlib>
#include <memory>
#include <vector>

#include <spdlog/cfg/env.h>
#include <spdlog/sinks/basic_file_sink.h>
#include <spdlog/sinks/stdout_color_sinks.h>

#include "core/error.h"
#include "core/progress.h"

namespace hv {

namespace {

// The console sink behind a progress bar: each line clears the bar first and has it drawn
// again after (core/progress.h), so that a log line never continues the bar's line.
class AboveProgressSink final : public spdlog::sinks::sink {
 public:
  explicit AboveProgressSink(std::shared_ptr<spdlog::sinks::sink> inner)
      : inner_(std::move(inner)) {}
  void log(const spdlog::details::log_msg& msg) override {
    write_above_progress([&] {
      inner_->log(msg);
      inner_->flush();
    });
  }
  void flush() override { inner_->flush(); }
  void set_pattern(const std::string& pattern) override { inner_->set_pattern(pattern); }
  void set_formatter(std::unique_ptr<spdlog::formatter> formatter) override {
    inner_->set_formatter(std::move(formatter));
  }

 private:
  std::shared_ptr<spdlog::sinks::sink> inner_;
};

}  // namespace

bool stderr_supports_color() {
  const char* no_color = std::getenv("NO_COLOR");
  if (no_color != nullptr && no_color[0] != '\0') return false;
  return isatty(STDERR_FILENO) != 0;
}

void setup_logging(const LogOptions& options) {
  std::vector<spdlog::sink_ptr> sinks;
  auto console = std::make_shared<spdlog::sinks::stderr_color_sink_mt>(
      stderr_supports_color() ? spdlog::color_mode::automatic : spdlog::color_mode::never);
  console->set_pattern("%^%l%$: %v");
  console->set_level(spdlog::level::trace);
  auto above_progress = std::make_shared<AboveProgressSink>(console);
  above_progress->set_level(spdlog::level::trace);
  sinks.push_back(above_progress);
  if (!options.log_file.empty()) {
    try {
      auto file = std::make_shared<spdlog::sinks::basic_file_sink_mt>(options.log_file, true);
      file->set_pattern("[%Y-%m-%d %H:%M:%S.%e] [%l] [t%t] %v");
      file->set_level(spdlog::level::trace);
      sinks.push_back(file);
    } catch (const spdlog::spdlog_ex& e) {
      fail(ExitCode::usage, "--log-file {}: cannot open: {}", options.log_file, e.what());
    }
  }
  auto logger = std::make_shared<spdlog::logger>("hv", sinks.begin(), sinks.end());
  spdlog::level::level_enum level = spdlog::level::info;
  if (options.quiet) level = spdlog::level::warn;
  if (options.verbosity == 1) level = spdlog::level::debug;
  if (options.verbosity >= 2) level = spdlog::level::trace;
  logger->set_level(level);
  logger->flush_on(spdlog::level::warn);
  spdlog::set_default_logger(logger);
  spdlog::cfg::load_env_levels();  // SPDLOG_LEVEL=debug etc. wins over the flags
}

}  // namespace hv
