// Annotations in PNG frames and slices: round tick values and their labels, text drawn through
// OpenImageIO (with the font hv names), a colour bar of the transfer function's colours, and
// frames without annotations left exactly as before.
#include <filesystem>
#include <string>
#include <vector>

#include <cstdlib>

#include <catch2/catch.hpp>

#include "image/annotate.h"
#include "image/image_output.h"
#include "render/frame_annotations.h"
#include "render/scene.h"
#include "skip.h"
#include "tool_run.h"

using namespace hv;

namespace {

bool font_available() {
  const std::array<int, 2> size = text_extent("0", TextStyle{});
  return size[0] > 0;
}

size_t changed_pixels(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b, int width,
                      int x0, int y0, int x1, int y1) {
  size_t n = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      const size_t i = (size_t(y) * width + x) * 4;
      n += (a[i] != b[i] || a[i + 1] != b[i + 1] || a[i + 2] != b[i + 2] || a[i + 3] != b[i + 3]);
    }
  return n;
}

}  // namespace

TEST_CASE("tick values are round and their labels as short as the spacing allows",
          "[image][annotate]") {
  CHECK(nice_ticks(0.0, 40.0, 5) == std::vector<double>{0, 10, 20, 30, 40});
  const std::vector<double> fine = nice_ticks(0.13, 0.92, 4);  // multiples of 0.2, not exact
  REQUIRE(fine.size() == 4);
  for (size_t i = 0; i < fine.size(); ++i) CHECK(fine[i] == Approx(0.2 * double(i + 1)));
  CHECK(nice_ticks(-3.0, 7.0, 5) == std::vector<double>{-2, 0, 2, 4, 6});
  CHECK(nice_ticks(1.0, 1.0).empty());
  CHECK(tick_label(0.2, 0.2) == "0.2");
  CHECK(tick_label(0.6000000000000001, 0.2) == "0.6");
  CHECK(tick_label(30.0, 10.0) == "30");
  CHECK(tick_label(0.0, 10.0) == "0");
  CHECK(tick_label(250000000.0, 1e8) == "2.5e+08");
}

TEST_CASE("text and a colour bar are drawn into RGBA bytes", "[image][annotate]") {
  if (!font_available()) return hv::test::skip("no font: install fonts-dejavu-core");
  const int w = 200, h = 120;
  const std::vector<uint8_t> blank(size_t(w) * h * 4, 0);
  std::vector<uint8_t> pixels = blank;
  Rgba8View view{pixels, w, h};
  CHECK(draw_text(view, 10, 30, "t = 1.25", TextStyle{}));
  CHECK(changed_pixels(pixels, blank, w, 10, 14, 90, 34) > 40);     // glyphs there
  CHECK(changed_pixels(pixels, blank, w, 100, 60, 200, 120) == 0);  // nothing elsewhere

  pixels = blank;
  ColorBar bar;
  bar.x = 150;
  bar.y = 20;
  bar.width = 10;
  bar.height = 80;
  bar.colors = {{255, 0, 0}, {0, 0, 255}};  // red at the bottom, blue on top
  bar.tick_positions = {0.0f, 1.0f};
  bar.tick_labels = {"0", "1"};
  bar.title = "p";
  draw_color_bar(view, bar);
  const uint8_t* top = &pixels[(size_t(22) * w + 155) * 4];
  const uint8_t* bottom = &pixels[(size_t(97) * w + 155) * 4];
  CHECK((int(top[0]) == 0 && int(top[2]) == 255 && int(top[3]) == 255));
  CHECK((int(bottom[0]) == 255 && int(bottom[2]) == 0));
  CHECK(changed_pixels(pixels, blank, w, 120, 10, 146, 110) > 10);  // labels left of the bar
  // A missing font leaves the text out and says so; it never throws.
  TextStyle missing;
  missing.font = "no-such-font-hv";
  CHECK_FALSE(draw_text(view, 10, 30, "x", missing));
}

TEST_CASE("a frame's annotations: the bar shows the transfer function's colours",
          "[image][annotate]") {
  if (!font_available()) return hv::test::skip("no font: install fonts-dejavu-core");
  Scene scene;
  scene.width = 160;
  scene.height = 120;
  scene.annotations.color_bar = true;
  scene.annotations.title = "Title";
  const std::vector<uint8_t> blank(size_t(160) * 120 * 4, 0);
  std::vector<uint8_t> pixels = blank;
  draw_frame_annotations(Rgba8View{pixels, 160, 120}, scene, {0.0f, 1.0f}, "p", "step 3");
  // The bar's top row is Cool to Warm's warm end, its bottom row the cool end.
  const auto colors = color_bar_colors(scene.transfer_function, {0.0f, 1.0f});
  const int bar_width = std::max(8, 160 / 48), margin = std::max(6, 120 / 40);
  const int x = 160 - margin - bar_width / 2, y_top = (120 - 60) / 2;
  const uint8_t* top = &pixels[(size_t(y_top) * 160 + x) * 4];
  // (the top row samples the map half a row below its end)
  CHECK(std::abs(int(top[0]) - int(colors.back()[0])) <= 4);
  CHECK(std::abs(int(top[2]) - int(colors.back()[2])) <= 4);
  CHECK(int(top[0]) > int(top[2]) + 100);                           // warm, not cool
  CHECK(changed_pixels(pixels, blank, 160, 0, 100, 60, 120) > 20);  // the label, bottom left
  CHECK(changed_pixels(pixels, blank, 160, 50, 0, 110, 20) > 20);   // the title, top centre
}
