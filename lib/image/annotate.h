// Annotations drawn into 8-bit sRGB images (straight alpha, what a PNG holds): text through
// OpenImageIO's ImageBufAlgo::render_text (FreeType; the default font is DejaVu Sans from
// fonts-dejavu-core) and a colour bar with tick labels. hv-render draws them into its PNG frames
// when a scene asks ([annotations], docs/scene.md), hv-inspect into its slices. Text that cannot
// be drawn (no such font) is left out with a warning, never an error: the frame stays.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace hv {

struct TextStyle {
  int size = 16;                           // pixels
  std::array<float, 4> color{1, 1, 1, 1};  // straight sRGB RGBA in [0, 1]
  std::string font = "DejaVuSans";         // a font name OpenImageIO finds, or a file
  bool shadow = true;                      // a dark outline, readable on any background
};

enum class TextAlign { left, center, right };

// An RGBA8 image the annotations draw into (width * height * 4 bytes, row 0 at the top).
struct Rgba8View {
  std::span<uint8_t> pixels;
  int width = 0;
  int height = 0;
};

// Draws `text` with its baseline at y, starting at (left), centred on (center) or ending at
// (right) x. Returns false (and warns once per font) when the font cannot be loaded.
bool draw_text(Rgba8View image, int x, int y, const std::string& text, const TextStyle& style,
               TextAlign align = TextAlign::left);

// Width and height of `text` in pixels (0, 0 when the font cannot be loaded).
std::array<int, 2> text_extent(const std::string& text, const TextStyle& style);

struct ColorBar {
  int x = 0, y = 0, width = 0, height = 0;     // the bar's rectangle, top-left at (x, y)
  std::vector<std::array<uint8_t, 3>> colors;  // sRGB, from the bottom (low) to the top (high)
  std::vector<float> tick_positions;           // in [0, 1] from the bottom
  std::vector<std::string> tick_labels;        // one per tick
  std::string title;                           // above the bar; empty: none
  bool labels_left = true;                     // labels left of the bar (a bar at the right edge)
  TextStyle style;
};

void draw_color_bar(Rgba8View image, const ColorBar& bar);

// About `target` round tick values (1, 2 or 5 times a power of ten) inside [lo, hi], for a
// colour bar or an axis. Empty when lo >= hi or either is not finite.
std::vector<double> nice_ticks(double lo, double hi, int target = 5);
// A tick's label with as many digits as the spacing of the ticks needs ("0.25", "1e+05").
std::string tick_label(double value, double spacing);

}  // namespace hv
