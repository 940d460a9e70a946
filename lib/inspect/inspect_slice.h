// hv-inspect --slice: the field on an axis-aligned cut plane through both grids, sampled as
// the renderer samples (near-body tets by barycentric interpolation where the plane meets
// them, else the finest AMR patch there, trilinear), coloured with a fixed perceptual map over
// a range that one peak cannot flatten (the 0.5-99.5 percentiles of the slice's own values,
// or --range), with the patch outlines and a colour bar with numbers at the right. A quick look
// that needs no renderer.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <utility>

#include "core/math.h"
#include "kernels/step_view.h"

namespace hv {

struct SlicePlane {
  int axis = 2;  // 0 x, 1 y, 2 z
  float value = 0.0f;
};
// "x=0.5", "z=-1e-3": Error(usage) naming the text when malformed.
SlicePlane parse_slice_plane(const std::string& text);

struct SliceImage {
  int width = 0;  // whole image, colour bar included
  int height = 0;
  int field_width = 0;         // the sampled area: columns [0, field_width)
  int u_axis = 0, v_axis = 1;  // world axes along the image's x and (upwards) y
  float u_lo = 0, u_hi = 0, v_lo = 0, v_hi = 0;
  float value_min = 0, value_max = 0;  // the colour range: the bar's bottom and top
  float data_min = 0, data_max = 0;    // the slice's own finite values
  std::vector<float> values;           // field_width * height, row 0 at the top; NaN where no grid
  std::vector<uint8_t> rgba;           // width * height * 4, sRGB, straight alpha
  uint64_t near_body_pixels = 0, amr_pixels = 0;

  // World position of the centre of pixel (x, y) of the sampled area.
  Vec3f pixel_position(int x, int y, float plane_value, int plane_axis) const;
};

// `field_width`: pixels across the sampled area (the height follows the domain's aspect).
// `range`: the colour range; unset: the 0.5-99.5 percentiles of the slice's finite values.
SliceImage render_slice(const StepView& step, const SlicePlane& plane, int field_width = 512,
                        std::optional<std::pair<float, float>> range = std::nullopt);

// The colour of the map at t in [0, 1] (sRGB bytes).
void slice_color(float t, uint8_t rgb[3]);

void write_slice_png(const std::string& path, const SliceImage& image);

}  // namespace hv
