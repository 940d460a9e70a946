// Progress reporting for long jobs. On a terminal: one redrawn bar with count, rate and ETA.
// Otherwise (a pipe, a batch log): a plain line at most every `plain_interval_s` seconds and
// one at the end. NO_COLOR turns off the colour of the bar. While a bar is on the screen, a log
// line goes through write_above_progress(): the bar is cleared, the line written, the bar drawn
// again, so that the two never share a line.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <mutex>
#include <string>

namespace hv {

enum class ProgressMode { automatic, always, never };

ProgressMode parse_progress_mode(const std::string& text);  // "auto" | "always" | "never"

class Progress {
 public:
  // `out` defaults to stderr; tests pass a file and force the style.
  Progress(std::string label, uint64_t total, ProgressMode mode = ProgressMode::automatic,
           std::FILE* out = nullptr);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void advance(uint64_t count = 1);  // thread-safe
  void finish();                     // prints the final line once

  // Text of the bar/line for `done` items after `elapsed_s` seconds (exposed for tests).
  static std::string format_line(const std::string& label, uint64_t done, uint64_t total,
                                 double elapsed_s, bool bar, bool color);

  bool uses_bar() const { return bar_; }
  bool enabled() const { return enabled_; }
  double plain_interval_s = 5.0;

 private:
  friend void write_above_progress(const std::function<void()>& write);
  void draw(bool final_line);
  void clear_line();
  bool drawn_ = false;                     // the bar is on the screen (not yet ended by a newline)
  uint64_t last_drawn_done_ = UINT64_MAX;  // the count of the last plain line

  std::string label_;
  uint64_t total_;
  std::FILE* out_;
  bool enabled_;
  bool bar_;
  bool color_;
  bool finished_ = false;
  std::atomic<uint64_t> done_{0};
  std::mutex mutex_;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
};

// Runs `write` (which prints whole lines to the bar's stream) with the bar of the active Progress
// cleared before and drawn again after; just runs it when no bar is shown. Thread-safe.
void write_above_progress(const std::function<void()>& write);

}  // namespace hv
