#include "image/annotate.h"

#include <algorithm>
#include <cmath>
#include <mutex>
#include <set>

#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace hv {
namespace {

OIIO::ImageBuf wrap(Rgba8View image) {
  const OIIO::ImageSpec spec(image.width, image.height, 4, OIIO::TypeDesc::UINT8);
  return OIIO::ImageBuf(spec, image.pixels.data());
}

void warn_font_once(const std::string& font, const std::string& why) {
  static std::mutex mutex;
  static std::set<std::string> warned;
  std::lock_guard<std::mutex> lock(mutex);
  if (warned.insert(font).second)
    spdlog::warn(
        "annotations: font \"{}\" cannot be loaded ({}); text is left out "
        "(install fonts-dejavu-core, or name a font file in annotations.font)",
        font, why.empty() ? "not found" : why);
}

void fill_rect(Rgba8View image, int x0, int y0, int x1, int y1, const std::array<uint8_t, 3>& c,
               uint8_t alpha = 255) {
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, image.width);
  y1 = std::min(y1, image.height);
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      uint8_t* p = &image.pixels[(static_cast<size_t>(y) * image.width + x) * 4];
      p[0] = c[0];
      p[1] = c[1];
      p[2] = c[2];
      p[3] = alpha;
    }
}

}  // namespace

bool draw_text(Rgba8View image, int x, int y, const std::string& text, const TextStyle& style,
               TextAlign align) {
  if (text.empty()) return true;
  OIIO::ImageBuf buf = wrap(image);
  const OIIO::ImageBufAlgo::TextAlignX align_x =
      align == TextAlign::left     ? OIIO::ImageBufAlgo::TextAlignX::Left
      : align == TextAlign::center ? OIIO::ImageBufAlgo::TextAlignX::Center
                                   : OIIO::ImageBufAlgo::TextAlignX::Right;
  const float* color = style.color.data();
  const bool ok = OIIO::ImageBufAlgo::render_text(
      buf, x, y, text, style.size, style.font, OIIO::cspan<float>(color, 4), align_x,
      OIIO::ImageBufAlgo::TextAlignY::Baseline, style.shadow ? 1 : 0);
  if (!ok) warn_font_once(style.font, buf.geterror());
  return ok;
}

std::array<int, 2> text_extent(const std::string& text, const TextStyle& style) {
  const OIIO::ROI roi = OIIO::ImageBufAlgo::text_size(text, style.size, style.font);
  if (!roi.defined()) return {0, 0};
  return {roi.width(), roi.height()};
}

void draw_color_bar(Rgba8View image, const ColorBar& bar) {
  if (bar.width <= 0 || bar.height <= 0 || bar.colors.empty()) return;
  // A one-pixel dark frame, then the colours from the bottom up.
  fill_rect(image, bar.x - 1, bar.y - 1, bar.x + bar.width + 1, bar.y + bar.height + 1,
            {20, 20, 20});
  for (int row = 0; row < bar.height; ++row) {
    const float t = 1.0f - (static_cast<float>(row) + 0.5f) / static_cast<float>(bar.height);
    const size_t i = std::min(bar.colors.size() - 1,
                              static_cast<size_t>(t * static_cast<float>(bar.colors.size())));
    fill_rect(image, bar.x, bar.y + row, bar.x + bar.width, bar.y + row + 1, bar.colors[i]);
  }
  const int tick = std::max(3, bar.width / 3);
  const std::array<uint8_t, 3> tick_color{
      static_cast<uint8_t>(std::lround(bar.style.color[0] * 255.0f)),
      static_cast<uint8_t>(std::lround(bar.style.color[1] * 255.0f)),
      static_cast<uint8_t>(std::lround(bar.style.color[2] * 255.0f))};
  for (size_t i = 0; i < bar.tick_positions.size(); ++i) {
    const float t = std::clamp(bar.tick_positions[i], 0.0f, 1.0f);
    const int y = bar.y + static_cast<int>(std::lround((1.0f - t) * (bar.height - 1)));
    const int x0 = bar.labels_left ? bar.x - tick : bar.x + bar.width;
    fill_rect(image, x0, y, x0 + tick, y + 1, tick_color);
    if (i < bar.tick_labels.size()) {
      // The label's middle on the tick: the baseline a third of the size below it.
      const int baseline = y + bar.style.size / 3;
      const int gap = tick + 2;
      if (bar.labels_left) {
        draw_text(image, bar.x - gap, baseline, bar.tick_labels[i], bar.style, TextAlign::right);
      } else {
        draw_text(image, bar.x + bar.width + gap, baseline, bar.tick_labels[i], bar.style,
                  TextAlign::left);
      }
    }
  }
  if (!bar.title.empty())
    draw_text(image, bar.x + bar.width, bar.y - bar.style.size / 2, bar.title, bar.style,
              TextAlign::right);
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> ticks;
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo) || target < 1) return ticks;
  const double rough = (hi - lo) / target;
  const double power = std::pow(10.0, std::floor(std::log10(rough)));
  const double fraction = rough / power;
  const double step = (fraction < 1.5   ? 1.0
                       : fraction < 3.5 ? 2.0
                       : fraction < 7.5 ? 5.0
                                        : 10.0) *
                      power;
  // Positions as multiples of the step, so that 0.1 + 0.2 rounding never shows in a label.
  for (double k = std::ceil(lo / step - 1e-9); k * step <= hi + step * 1e-9; k += 1.0)
    ticks.push_back(k * step == 0.0 ? 0.0 : k * step);
  return ticks;
}

std::string tick_label(double value, double spacing) {
  if (value == 0.0) return "0";
  const double magnitude = std::fabs(value);
  if (magnitude >= 1e6 || magnitude < 1e-4) return fmt::format("{:.3g}", value);
  const int decimals =
      spacing > 0.0 ? std::max(0, static_cast<int>(std::ceil(-std::log10(spacing) - 1e-9))) : 3;
  return fmt::format("{:.{}f}", value, std::min(decimals, 6));
}

}  // namespace hv
