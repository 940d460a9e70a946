#include "render/frame_annotations.h"

#include <algorithm>
#include <cmath>

namespace hv {

std::vector<std::array<uint8_t, 3>> color_bar_colors(const TransferFunction& tf, ScalarRange range,
                                                     int count) {
  std::vector<std::array<uint8_t, 3>> colors(static_cast<size_t>(count));
  for (int i = 0; i < count; ++i) {
    const float u = count > 1 ? static_cast<float>(i) / static_cast<float>(count - 1) : 0.0f;
    const float value = range.lo + u * (range.hi - range.lo);
    const Vec3f c = tf.colors.color_at(tf.data_units ? value : u);
    for (int k = 0; k < 3; ++k)
      colors[static_cast<size_t>(i)][static_cast<size_t>(k)] =
          static_cast<uint8_t>(std::lround(std::clamp(c[k], 0.0f, 1.0f) * 255.0f));
  }
  return colors;
}

void draw_frame_annotations(Rgba8View image, const Scene& scene, ScalarRange range,
                            const std::string& field, const std::string& label) {
  const Annotations& a = scene.annotations;
  if (!a.any()) return;
  TextStyle style;
  style.size = a.font_size_for(image.height);
  style.color = {a.text_color.x, a.text_color.y, a.text_color.z, 1.0f};
  style.font = a.font;
  const int margin = std::max(6, image.height / 40);

  if (a.color_bar) {
    ColorBar bar;
    bar.width = std::max(8, image.width / 48);
    bar.height = std::max(16, image.height / 2);
    bar.x = image.width - margin - bar.width;
    bar.y = (image.height - bar.height) / 2;
    bar.colors = color_bar_colors(scene.transfer_function, range);
    const std::vector<double> ticks = nice_ticks(range.lo, range.hi, 5);
    const double spacing = ticks.size() > 1 ? ticks[1] - ticks[0] : range.hi - range.lo;
    for (double t : ticks) {
      bar.tick_positions.push_back(static_cast<float>((t - range.lo) / (range.hi - range.lo)));
      bar.tick_labels.push_back(tick_label(t, spacing));
    }
    bar.title = a.color_bar_title.empty() ? field : a.color_bar_title;
    bar.style = style;
    draw_color_bar(image, bar);
  }
  if (!a.title.empty())
    draw_text(image, image.width / 2, margin + style.size, a.title, style, TextAlign::center);
  if (!label.empty()) draw_text(image, margin, image.height - margin, label, style);
}

}  // namespace hv
