#include "core/parse.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <unordered_set>

#include <fmt/format.h>

#include "core/error.h"

namespace hv {

namespace {

std::string trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

bool parse_int(const std::string& s, int64_t& value) {
  if (s.empty()) return false;
  const char* first = s.data();
  const char* last = s.data() + s.size();
  auto [ptr, ec] = std::from_chars(first, last, value);
  return ec == std::errc() && ptr == last;
}

}  // namespace

std::vector<int64_t> parse_index_list(const std::string& text, Repeats repeats,
                                      const std::string& flag) {
  const std::string where =
      flag.empty() ? fmt::format("index list '{}'", text) : fmt::format("{} {}", flag, text);
  std::vector<int64_t> result;
  std::unordered_set<int64_t> seen;
  const std::string all = trim(text);
  if (all.empty()) fail(ExitCode::usage, "{}: empty index list", where);
  size_t start = 0;
  while (start <= all.size()) {
    size_t comma = all.find(',', start);
    if (comma == std::string::npos) comma = all.size();
    const std::string item = trim(all.substr(start, comma - start));
    if (item.empty()) fail(ExitCode::usage, "{}: empty item", where);
    int64_t first = 0, last = 0, stride = 1;
    std::string range = item;
    const size_t colon = item.find(':');
    if (colon != std::string::npos) {
      range = item.substr(0, colon);
      if (!parse_int(item.substr(colon + 1), stride) || stride < 1)
        fail(ExitCode::usage, "{}: bad stride in '{}' (expected an integer >= 1)", where, item);
    }
    const size_t dash = range.find('-', 1);  // a leading '-' would be a sign: rejected below
    if (dash == std::string::npos) {
      if (!parse_int(range, first) || first < 0)
        fail(ExitCode::usage, "{}: '{}' is not a non-negative integer", where, range);
      last = first;
      if (colon != std::string::npos)
        fail(ExitCode::usage, "{}: a stride needs a range, as in 0-10:2", where);
    } else {
      if (!parse_int(range.substr(0, dash), first) || !parse_int(range.substr(dash + 1), last) ||
          first < 0 || last < 0)
        fail(ExitCode::usage, "{}: bad range '{}' (expected A-B)", where, range);
      if (last < first) fail(ExitCode::usage, "{}: range '{}' runs backwards", where, range);
    }
    if ((last - first) / stride > 100'000'000)
      fail(ExitCode::usage, "{}: range '{}' is too long", where, range);
    for (int64_t i = first; i <= last; i += stride)
      if (repeats == Repeats::keep || seen.insert(i).second) result.push_back(i);
    start = comma + 1;
  }
  return result;
}

ImageSize parse_image_size(const std::string& text) {
  const std::string t = trim(text);
  const size_t x = t.find_first_of("xX");
  int64_t w = 0, h = 0;
  if (x == std::string::npos || !parse_int(t.substr(0, x), w) || !parse_int(t.substr(x + 1), h))
    fail(ExitCode::usage, "image size '{}': expected WIDTHxHEIGHT, as in 1024x1024", text);
  if (w < 1 || h < 1 || w > 32768 || h > 32768)
    fail(ExitCode::usage, "image size '{}': each side must be between 1 and 32768", text);
  return {static_cast<int>(w), static_cast<int>(h)};
}

uint64_t parse_byte_size(const std::string& text) {
  const std::string t = trim(text);
  size_t end = 0;
  while (end < t.size() && (std::isdigit(static_cast<unsigned char>(t[end])) || t[end] == '.'))
    ++end;
  const std::string number = t.substr(0, end);
  std::string unit = trim(t.substr(end));
  std::transform(unit.begin(), unit.end(), unit.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  double value = 0;
  auto [ptr, ec] = std::from_chars(number.data(), number.data() + number.size(), value);
  if (number.empty() || ec != std::errc() || ptr != number.data() + number.size())
    fail(ExitCode::usage, "byte size '{}': expected a number with an optional unit, as in 8GiB",
         text);
  double scale = 1;
  if (unit.empty() || unit == "b")
    scale = 1;
  else if (unit == "k" || unit == "kb")
    scale = 1e3;
  else if (unit == "m" || unit == "mb")
    scale = 1e6;
  else if (unit == "g" || unit == "gb")
    scale = 1e9;
  else if (unit == "t" || unit == "tb")
    scale = 1e12;
  else if (unit == "kib")
    scale = 1024.0;
  else if (unit == "mib")
    scale = 1024.0 * 1024;
  else if (unit == "gib")
    scale = 1024.0 * 1024 * 1024;
  else if (unit == "tib")
    scale = 1024.0 * 1024 * 1024 * 1024;
  else
    fail(ExitCode::usage, "byte size '{}': unknown unit '{}' (use KiB, MiB, GiB, TiB, K, M, G, T)",
         text, unit);
  const double bytes = value * scale;
  if (!std::isfinite(bytes) || bytes >= 1.8e19)
    fail(ExitCode::usage, "byte size '{}' is too large", text);
  return static_cast<uint64_t>(std::llround(bytes));
}

std::string format_bytes(uint64_t bytes) {
  const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB"};
  double value = static_cast<double>(bytes);
  int unit = 0;
  while (value >= 1024.0 && unit < 4) {
    value /= 1024.0;
    ++unit;
  }
  if (unit == 0) return fmt::format("{} B", bytes);
  return fmt::format("{:.2f} {}", value, units[unit]);
}

}  // namespace hv
