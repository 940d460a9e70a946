// The scene's transfer function: colours (inline points or a ParaView colour map) and opacity
// points over a scalar range, turned into the renderer's table of (linear r, g, b,
// extinction per unit length) entries (render/renderer.h RenderSettings::transfer_function).
//
// Opacity is given as ParaView gives it: the opacity of a slab of constant value and
// thickness `unit_distance` (ParaView's "Scalar Opacity Unit Distance"). The extinction is
// then -ln(1 - opacity) / unit_distance, so the look does not change with the sampling rate.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/math.h"
#include "render/colormap.h"

namespace hv {

struct ScalarRange {
  float lo = 0.0f;
  float hi = 1.0f;
};

struct TransferFunction {
  // Colours with positions in [0, 1] over the range (a loaded ParaView map is rescaled from the
  // span of its points onto [0, 1], as ParaView applies a preset), or in data units when
  // `data_units` is set. The map's own opacity points are used when `opacity` is empty.
  ColorMap colors;
  // Where the colours came from, for the printed scene: a preset's name (from colormap_file, or
  // one of the compiled-in presets when colormap_file is empty); both empty for inline colours.
  std::string colormap_file;
  std::string colormap_name;
  std::vector<OpacityPoint> opacity;
  // The opacity is the default ramp (no opacity in the scene or its colour map): its direction
  // is the data's to decide (orient_default_opacity).
  bool default_opacity = true;
  bool data_units = false;
  // The scalar range the table covers; unset: the field's range in the data.
  std::optional<ScalarRange> range;
  // World length over which an opacity point's opacity is reached; 0: automatic (a
  // hundredth of the domain diagonal).
  float unit_distance = 0.0f;
  // Entries of the renderer's table.
  int table_entries = 1024;

  // The default map: ParaView's "Cool to Warm" (Diverging) with the default opacity ramp.
  static TransferFunction cool_to_warm();
};

// The default opacity: transparent over the quarter of the range at one end, rising linearly
// to kDefaultOpacity at the other. `rising`: the low end is hidden.
inline constexpr float kDefaultOpacity = 0.5f;
std::vector<OpacityPoint> default_opacity_ramp(bool rising);

// Points the default ramp away from where the field's values mostly lie (the free stream), so
// that what differs from it shows: with `median` (of every value of the store) in the upper
// half of `range` the ramp falls (pressure, whose free stream is its highest value), else it
// rises. Returns whether it rises. Leaves a scene's own opacity (and data units) alone.
bool orient_default_opacity(TransferFunction& tf, ScalarRange range, float median);

// Rescales a colour map's colour and opacity points from the span of its colour points onto
// [0, 1] (a map with a single point or zero span maps it to 0).
ColorMap normalized_colormap(const ColorMap& map);

// The range the table covers: the scene's range when set, else `data_range` (widened to a
// non-empty interval when the data are constant or not finite).
ScalarRange resolve_range(const TransferFunction& tf, ScalarRange data_range);

// The transfer function sampled for the renderer: `tf.table_entries` entries evenly spaced over
// `range`, each (linear r, g, b, extinction per world unit); the renderer resamples it to its
// pre-integration table (preintegration.h prepare_tf_table). unit_distance > 0.
std::vector<Vec4f> sample_transfer_function(const TransferFunction& tf, ScalarRange range,
                                            float unit_distance);

// -ln(1 - opacity) / unit_distance, with opacity clamped below 1 so the extinction is finite.
float opacity_to_extinction(float opacity, float unit_distance);

}  // namespace hv
