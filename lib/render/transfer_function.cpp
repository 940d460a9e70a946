#include "render/transfer_function.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "image/srgb.h"

namespace hv {

TransferFunction TransferFunction::cool_to_warm() {
  TransferFunction tf;
  tf.colors.name = "Cool to Warm";
  tf.colors.space = ColorSpace::diverging;
  // ParaView's default map (Moreland 2009).
  tf.colors.colors = {{0.0f, {0.231373f, 0.298039f, 0.752941f}},
                      {0.5f, {0.865003f, 0.865003f, 0.865003f}},
                      {1.0f, {0.705882f, 0.0156863f, 0.14902f}}};
  tf.opacity = default_opacity_ramp(true);
  return tf;
}

std::vector<OpacityPoint> default_opacity_ramp(bool rising) {
  if (rising) return {{0.0f, 0.0f}, {0.25f, 0.0f}, {1.0f, kDefaultOpacity}};
  return {{0.0f, kDefaultOpacity}, {0.75f, 0.0f}, {1.0f, 0.0f}};
}

bool orient_default_opacity(TransferFunction& tf, ScalarRange range, float median) {
  if (!tf.default_opacity || tf.data_units) return true;
  const float position = range.hi > range.lo ? (median - range.lo) / (range.hi - range.lo) : 0.0f;
  const bool rising = !(position > 0.5f);
  tf.opacity = default_opacity_ramp(rising);
  return rising;
}

ColorMap normalized_colormap(const ColorMap& map) {
  HV_CHECK(!map.colors.empty());
  ColorMap out = map;
  const float lo = map.x_min(), span = map.x_max() - map.x_min();
  auto rescale = [&](float x) { return span > 0.0f ? (x - lo) / span : 0.0f; };
  for (auto& p : out.colors) p.x = rescale(p.x);
  for (auto& p : out.opacities) p.x = rescale(p.x);
  return out;
}

ScalarRange resolve_range(const TransferFunction& tf, ScalarRange data_range) {
  if (tf.range) return *tf.range;
  ScalarRange r = data_range;
  if (!std::isfinite(r.lo) || !std::isfinite(r.hi)) r = {0.0f, 1.0f};
  if (!(r.hi > r.lo)) {
    // A constant field still needs an interval; widen it symmetrically.
    const float pad = std::max(std::fabs(r.lo) * 1e-3f, 1e-6f);
    r = {r.lo - pad, r.hi + pad};
  }
  return r;
}

float opacity_to_extinction(float opacity, float unit_distance) {
  HV_CHECK(unit_distance > 0.0f);
  const float clamped = std::clamp(opacity, 0.0f, 0.99999f);
  return -std::log1p(-clamped) / unit_distance;
}

std::vector<Vec4f> sample_transfer_function(const TransferFunction& tf, ScalarRange range,
                                            float unit_distance) {
  HV_CHECK(tf.table_entries >= 2);
  HV_CHECK(range.hi > range.lo);
  HV_CHECK(!tf.colors.colors.empty());
  std::vector<Vec4f> table(static_cast<size_t>(tf.table_entries));
  const float span = range.hi - range.lo;
  for (int i = 0; i < tf.table_entries; ++i) {
    const float u = static_cast<float>(i) / static_cast<float>(tf.table_entries - 1);
    const float value = range.lo + u * span;
    const float position = tf.data_units ? value : u;
    const Vec3f display = tf.colors.color_at(position);
    const float opacity = tf.opacity.empty() ? tf.colors.opacity_at(position)
                                             : interpolate_opacity(tf.opacity, position);
    table[i] = Vec4f{srgb_to_linear(display.x), srgb_to_linear(display.y),
                     srgb_to_linear(display.z), opacity_to_extinction(opacity, unit_distance)};
  }
  return table;
}

}  // namespace hv
