#include "core/progress.h"

#include <unistd.h>

#include <cmath>

#include <fmt/format.h>

#include "core/error.h"
#include "core/log.h"

namespace hv {

namespace {

// The bar on the screen now (at most one: tools show one progress display at a time). Lock
// order: g_active_mutex, then the bar's own mutex; a Progress never takes g_active_mutex while
// holding its own.
std::mutex g_active_mutex;
Progress* g_active = nullptr;

}  // namespace

ProgressMode parse_progress_mode(const std::string& text) {
  if (text == "auto") return ProgressMode::automatic;
  if (text == "always") return ProgressMode::always;
  if (text == "never") return ProgressMode::never;
  fail(ExitCode::usage, "--progress: expected auto, always or never, got '{}'", text);
}

Progress::Progress(std::string label, uint64_t total, ProgressMode mode, std::FILE* out)
    : label_(std::move(label)), total_(total), out_(out != nullptr ? out : stderr) {
  const bool tty = isatty(fileno(out_)) != 0;
  enabled_ = mode != ProgressMode::never;
  // "always" draws the bar even into a pipe; "auto" draws it on a terminal, plain lines elsewhere.
  bar_ = mode == ProgressMode::always || (mode == ProgressMode::automatic && tty);
  color_ = bar_ && tty && stderr_supports_color();
  start_ = last_draw_ = std::chrono::steady_clock::now();
  if (enabled_ && bar_) {
    std::lock_guard<std::mutex> lock(g_active_mutex);
    g_active = this;
  }
}

Progress::~Progress() {
  finish();
}

void write_above_progress(const std::function<void()>& write) {
  std::lock_guard<std::mutex> lock(g_active_mutex);
  Progress* bar = g_active;
  if (bar == nullptr) {
    write();
    return;
  }
  std::lock_guard<std::mutex> bar_lock(bar->mutex_);
  const bool was_drawn = bar->drawn_;
  if (was_drawn) bar->clear_line();
  write();
  if (was_drawn) bar->draw(false);
}

void Progress::clear_line() {
  std::fputs("\r\x1b[K", out_);
  std::fflush(out_);
}

static std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "--:--";
  const auto total = static_cast<long long>(seconds + 0.5);
  if (total >= 3600)
    return fmt::format("{}:{:02}:{:02}", total / 3600, (total / 60) % 60, total % 60);
  return fmt::format("{:02}:{:02}", total / 60, total % 60);
}

std::string Progress::format_line(const std::string& label, uint64_t done, uint64_t total,
                                  double elapsed_s, bool bar, bool color) {
  const double rate = elapsed_s > 0 ? static_cast<double>(done) / elapsed_s : 0.0;
  const double eta = (rate > 0 && total >= done) ? static_cast<double>(total - done) / rate : NAN;
  const double fraction = total > 0 ? static_cast<double>(done) / static_cast<double>(total) : 1.0;
  if (!bar) {
    return fmt::format("{}: {}/{} ({:.0f}%), {:.2f}/s, elapsed {}, eta {}", label, done, total,
                       100.0 * fraction, rate, format_duration(elapsed_s), format_duration(eta));
  }
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(fraction * kWidth + 1e-9);
  std::string cells(static_cast<size_t>(filled), '#');
  cells += std::string(static_cast<size_t>(kWidth - filled), '-');
  if (color) cells = "\x1b[32m" + cells + "\x1b[0m";
  return fmt::format("{} [{}] {}/{} {:.2f}/s eta {}", label, cells, done, total, rate,
                     format_duration(eta));
}

void Progress::advance(uint64_t count) {
  done_.fetch_add(count);
  if (!enabled_) return;
  std::lock_guard<std::mutex> lock(mutex_);
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_draw_).count();
  if ((bar_ && since >= 0.1) || (!bar_ && since >= plain_interval_s)) {
    last_draw_ = now;
    draw(false);
  }
}

void Progress::finish() {
  {
    std::lock_guard<std::mutex> lock(g_active_mutex);
    if (g_active == this) g_active = nullptr;
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (finished_ || !enabled_) return;
  finished_ = true;
  draw(true);
}

void Progress::draw(bool final_line) {
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const uint64_t done = done_.load();
  // A plain final line that would repeat the last one (everything done) is left out.
  if (!bar_ && final_line && done == last_drawn_done_) return;
  last_drawn_done_ = done;
  const std::string line = format_line(label_, done, total_, elapsed, bar_, color_);
  if (bar_) {
    std::fprintf(out_, "\r%s\x1b[K%s", line.c_str(), final_line ? "\n" : "");
    drawn_ = !final_line;
  } else {
    std::fprintf(out_, "%s\n", line.c_str());
  }
  std::fflush(out_);
}

}  // namespace hv
