#include "render/frame_range.h"

#include <charconv>

#include <fmt/format.h>

#include "core/error.h"

namespace hv {
namespace {

bool parse_frame(const std::string& text, int64_t& value) {
  if (text.empty()) return false;
  const char* end = text.data() + text.size();
  const auto [ptr, ec] = std::from_chars(text.data(), end, value);
  return ec == std::errc() && ptr == end && value >= 0;
}

}  // namespace

FrameRange parse_frame_range(const std::string& text, int64_t frame_count,
                             const std::string& flag) {
  const std::string where = fmt::format("{} {}", flag, text);
  if (text.find_first_of(",:") != std::string::npos)
    fail(ExitCode::usage,
         "{}: {} takes one range of output frames, A-B (e.g. 3-5), A or A-; the store steps a "
         "movie shows are --steps (e.g. --steps 0-263:2)",
         where, flag);
  FrameRange range;
  const size_t dash = text.find('-');
  if (dash == std::string::npos) {
    if (!parse_frame(text, range.first))
      fail(ExitCode::usage, "{}: expected A-B, A or A- (output frame numbers from 0)", where);
    range.last = range.first;
  } else {
    const std::string a = text.substr(0, dash), b = text.substr(dash + 1);
    if (!parse_frame(a, range.first) || (!b.empty() && !parse_frame(b, range.last)))
      fail(ExitCode::usage, "{}: expected A-B, A or A- (output frame numbers from 0)", where);
    if (b.empty()) range.last = frame_count - 1;
    if (range.last < range.first)
      fail(ExitCode::usage, "{}: the range runs backwards ({} is after {})", where, range.first,
           range.last);
  }
  if (range.first >= frame_count || range.last >= frame_count)
    fail(ExitCode::usage, "{}: the movie has frames 0-{} ({} frames)", where, frame_count - 1,
         frame_count);
  return range;
}

std::string format_frame_range(const FrameRange& range) {
  if (range.count() == 0) return "none";
  if (range.count() == 1) return std::to_string(range.first);
  return fmt::format("{}-{}", range.first, range.last);
}

}  // namespace hv
