// Colour maps as ParaView defines them: RGB control points (position, r, g, b) interpolated in
// one of ParaView's colour spaces, plus optional opacity points. Read from ParaView's preset
// JSON ("Save as preset" / the files under share/paraview-*/...): an array of objects with
// "Name", "ColorSpace", "RGBPoints" [x, r, g, b, ...] and optionally "Points"
// [x, opacity, midpoint, sharpness, ...].
//
// ParaView's RGB values are display values (sRGB-encoded); color_at() interpolates them as
// ParaView does and returns display values too. The transfer function converts to linear.
#pragma once

#include <string>
#include <vector>

#include "core/math.h"

namespace hv {

enum class ColorSpace { rgb, hsv, lab, diverging };
const char* color_space_name(ColorSpace space);
// "RGB", "HSV", "Lab", "CIELAB", "Diverging" (case-insensitive); throws hv::Error(usage)
// naming `where` for anything else.
ColorSpace parse_color_space(const std::string& text, const std::string& where);

struct ColorPoint {
  float x = 0.0f;
  Vec3f rgb;  // display (sRGB-encoded) values in [0, 1]
};

struct OpacityPoint {
  float x = 0.0f;
  float opacity = 0.0f;  // in [0, 1]
};

struct ColorMap {
  std::string name;
  ColorSpace space = ColorSpace::rgb;
  std::vector<ColorPoint> colors;       // sorted by x, at least one
  std::vector<OpacityPoint> opacities;  // sorted by x, may be empty

  // The interpolated display colour at x; clamped to the end points outside them.
  Vec3f color_at(float x) const;
  // The piecewise-linear opacity at x (clamped); 1 when the map has no opacity points.
  float opacity_at(float x) const;
  // The span of the colour points.
  float x_min() const { return colors.front().x; }
  float x_max() const { return colors.back().x; }
};

// Piecewise-linear opacity through `points` (sorted by x), clamped to the end points; 1 when
// there are none.
float interpolate_opacity(const std::vector<OpacityPoint>& points, float x);

// Parses ParaView preset JSON text. `source` names the file in messages. With `name` empty
// the first preset is taken; otherwise the one with that "Name". Throws hv::Error(usage)
// naming the source, the preset and the key for malformed presets.
ColorMap parse_paraview_colormap(const std::string& json_text, const std::string& source,
                                 const std::string& name = {});
ColorMap load_paraview_colormap(const std::string& path, const std::string& name = {});

// Colour space conversions used by the interpolation (exposed for tests). RGB is sRGB-encoded,
// D65 white; Lab is CIE L*a*b*; Msh is Moreland's polar form of Lab.
Vec3f rgb_to_lab(const Vec3f& rgb);
Vec3f lab_to_rgb(const Vec3f& lab);
Vec3f lab_to_msh(const Vec3f& lab);
Vec3f msh_to_lab(const Vec3f& msh);
Vec3f rgb_to_hsv(const Vec3f& rgb);
Vec3f hsv_to_rgb(const Vec3f& hsv);
// Interpolates between two display colours in `space` (t in [0, 1]).
Vec3f interpolate_color(const Vec3f& a, const Vec3f& b, float t, ColorSpace space);

}  // namespace hv
