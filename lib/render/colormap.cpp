#include "render/colormap.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <sstream>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "core/error.h"

namespace hv {
namespace {

constexpr double kPi = 3.14159265358979323846;
// D65 reference white of the XYZ <-> Lab conversion (VTK's and ParaView's values).
constexpr double kWhiteX = 0.9505, kWhiteY = 1.0, kWhiteZ = 1.089;

double srgb_decode(double v) {
  return v > 0.04045 ? std::pow((v + 0.055) / 1.055, 2.4) : v / 12.92;
}
double srgb_encode(double v) {
  return v > 0.0031308 ? 1.055 * std::pow(v, 1.0 / 2.4) - 0.055 : 12.92 * v;
}
double lab_f(double v) {
  return v > 0.008856 ? std::cbrt(v) : 7.787 * v + 16.0 / 116.0;
}
double lab_f_inverse(double f) {
  const double cube = f * f * f;
  return cube > 0.008856 ? cube : (f - 16.0 / 116.0) / 7.787;
}

std::string lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

// Moreland (2009), "Diverging Color Maps for Scientific Visualization", section 3: when one
// end is unsaturated its hue is spun toward the saturated end so the blend stays perceptual.
double adjust_hue(const Vec3f& msh, double unsaturated_m) {
  const double m = msh.x, s = msh.y, h = msh.z;
  if (m >= unsaturated_m - 0.1) return h;
  const double spin = s * std::sqrt(unsaturated_m * unsaturated_m - m * m) / (m * std::sin(s));
  return h > -kPi / 3.0 ? h + spin : h - spin;
}

Vec3f interpolate_diverging(const Vec3f& rgb_a, const Vec3f& rgb_b, float t) {
  Vec3f a = lab_to_msh(rgb_to_lab(rgb_a));
  Vec3f b = lab_to_msh(rgb_to_lab(rgb_b));
  double s = t;
  // Two distinct saturated hues: pass through an unsaturated white in the middle.
  double hue_gap = std::fabs(a.z - b.z);
  if (hue_gap > kPi) hue_gap = 2.0 * kPi - hue_gap;
  if (a.y > 0.05 && b.y > 0.05 && hue_gap > kPi / 3.0) {
    const float mid_m = static_cast<float>(std::max({static_cast<double>(a.x), double(b.x), 88.0}));
    if (t < 0.5f) {
      b = Vec3f{mid_m, 0.0f, 0.0f};
      s = 2.0 * t;
    } else {
      a = Vec3f{mid_m, 0.0f, 0.0f};
      s = 2.0 * t - 1.0;
    }
  }
  if (a.y < 0.05f && b.y > 0.05f) {
    a.z = static_cast<float>(adjust_hue(b, a.x));
  } else if (b.y < 0.05f && a.y > 0.05f) {
    b.z = static_cast<float>(adjust_hue(a, b.x));
  }
  const Vec3f msh{static_cast<float>((1.0 - s) * a.x + s * b.x),
                  static_cast<float>((1.0 - s) * a.y + s * b.y),
                  static_cast<float>((1.0 - s) * a.z + s * b.z)};
  return lab_to_rgb(msh_to_lab(msh));
}

std::vector<float> number_array(const nlohmann::json& preset, const char* key,
                                const std::string& where) {
  const auto it = preset.find(key);
  if (it == preset.end()) return {};
  if (!it->is_array()) fail(ExitCode::usage, "{}: \"{}\" is not an array of numbers", where, key);
  std::vector<float> values;
  for (const auto& v : *it) {
    if (!v.is_number())
      fail(ExitCode::usage, "{}: \"{}\" holds a non-number ({})", where, key, v.dump());
    values.push_back(v.get<float>());
  }
  return values;
}

}  // namespace

const char* color_space_name(ColorSpace space) {
  switch (space) {
    case ColorSpace::rgb:
      return "RGB";
    case ColorSpace::hsv:
      return "HSV";
    case ColorSpace::lab:
      return "Lab";
    case ColorSpace::diverging:
      return "Diverging";
  }
  return "?";
}

ColorSpace parse_color_space(const std::string& text, const std::string& where) {
  const std::string key = lower(text);
  if (key == "rgb") return ColorSpace::rgb;
  if (key == "hsv") return ColorSpace::hsv;
  if (key == "lab" || key == "cielab") return ColorSpace::lab;
  if (key == "diverging") return ColorSpace::diverging;
  fail(ExitCode::usage, "{}: colour space \"{}\" is not one of RGB, HSV, Lab, Diverging", where,
       text);
}

Vec3f rgb_to_lab(const Vec3f& rgb) {
  const double r = srgb_decode(rgb.x), g = srgb_decode(rgb.y), b = srgb_decode(rgb.z);
  const double x = r * 0.4124 + g * 0.3576 + b * 0.1805;
  const double y = r * 0.2126 + g * 0.7152 + b * 0.0722;
  const double z = r * 0.0193 + g * 0.1192 + b * 0.9505;
  const double fx = lab_f(x / kWhiteX), fy = lab_f(y / kWhiteY), fz = lab_f(z / kWhiteZ);
  return {static_cast<float>(116.0 * fy - 16.0), static_cast<float>(500.0 * (fx - fy)),
          static_cast<float>(200.0 * (fy - fz))};
}

Vec3f lab_to_rgb(const Vec3f& lab) {
  const double fy = (lab.x + 16.0) / 116.0;
  const double fx = lab.y / 500.0 + fy;
  const double fz = fy - lab.z / 200.0;
  const double x = kWhiteX * lab_f_inverse(fx), y = kWhiteY * lab_f_inverse(fy),
               z = kWhiteZ * lab_f_inverse(fz);
  const double r = x * 3.2406 + y * -1.5372 + z * -0.4986;
  const double g = x * -0.9689 + y * 1.8758 + z * 0.0415;
  const double b = x * 0.0557 + y * -0.2040 + z * 1.0570;
  auto encode = [](double v) {
    return static_cast<float>(std::clamp(srgb_encode(std::max(v, 0.0)), 0.0, 1.0));
  };
  return {encode(r), encode(g), encode(b)};
}

Vec3f lab_to_msh(const Vec3f& lab) {
  const double m = std::sqrt(double(lab.x) * lab.x + double(lab.y) * lab.y + double(lab.z) * lab.z);
  const double s = m > 0.001 ? std::acos(std::clamp(lab.x / m, -1.0, 1.0)) : 0.0;
  const double h = s > 0.001 ? std::atan2(lab.z, lab.y) : 0.0;
  return {static_cast<float>(m), static_cast<float>(s), static_cast<float>(h)};
}

Vec3f msh_to_lab(const Vec3f& msh) {
  return {msh.x * std::cos(msh.y), msh.x * std::sin(msh.y) * std::cos(msh.z),
          msh.x * std::sin(msh.y) * std::sin(msh.z)};
}

Vec3f rgb_to_hsv(const Vec3f& rgb) {
  const float hi = std::max({rgb.x, rgb.y, rgb.z});
  const float lo = std::min({rgb.x, rgb.y, rgb.z});
  const float delta = hi - lo;
  float h = 0.0f;
  if (delta > 0.0f) {
    if (hi == rgb.x) {
      h = (rgb.y - rgb.z) / delta;
    } else if (hi == rgb.y) {
      h = 2.0f + (rgb.z - rgb.x) / delta;
    } else {
      h = 4.0f + (rgb.x - rgb.y) / delta;
    }
    h /= 6.0f;
    if (h < 0.0f) h += 1.0f;
  }
  return {h, hi > 0.0f ? delta / hi : 0.0f, hi};
}

Vec3f hsv_to_rgb(const Vec3f& hsv) {
  const float h6 = (hsv.x - std::floor(hsv.x)) * 6.0f;
  const int sector = std::min(static_cast<int>(h6), 5);
  const float f = h6 - static_cast<float>(sector);
  const float v = hsv.z, s = hsv.y;
  const float p = v * (1.0f - s), q = v * (1.0f - s * f), t = v * (1.0f - s * (1.0f - f));
  switch (sector) {
    case 0:
      return {v, t, p};
    case 1:
      return {q, v, p};
    case 2:
      return {p, v, t};
    case 3:
      return {p, q, v};
    case 4:
      return {t, p, v};
    default:
      return {v, p, q};
  }
}

Vec3f interpolate_color(const Vec3f& a, const Vec3f& b, float t, ColorSpace space) {
  switch (space) {
    case ColorSpace::rgb:
      return a * (1.0f - t) + b * t;
    case ColorSpace::lab:
      return lab_to_rgb(rgb_to_lab(a) * (1.0f - t) + rgb_to_lab(b) * t);
    case ColorSpace::hsv: {
      Vec3f ha = rgb_to_hsv(a), hb = rgb_to_hsv(b);
      // The shorter way round the hue circle (VTK's HSVWrap, ParaView's default).
      if (hb.x - ha.x > 0.5f) ha.x += 1.0f;
      if (ha.x - hb.x > 0.5f) hb.x += 1.0f;
      return hsv_to_rgb(ha * (1.0f - t) + hb * t);
    }
    case ColorSpace::diverging:
      return interpolate_diverging(a, b, t);
  }
  return a;
}

Vec3f ColorMap::color_at(float x) const {
  HV_CHECK(!colors.empty());
  if (x <= colors.front().x || colors.size() == 1) return colors.front().rgb;
  if (x >= colors.back().x) return colors.back().rgb;
  const auto upper = std::upper_bound(colors.begin(), colors.end(), x,
                                      [](float v, const ColorPoint& p) { return v < p.x; });
  const ColorPoint& hi = *upper;
  const ColorPoint& lo = *(upper - 1);
  const float span = hi.x - lo.x;
  const float t = span > 0.0f ? (x - lo.x) / span : 1.0f;
  return interpolate_color(lo.rgb, hi.rgb, t, space);
}

float interpolate_opacity(const std::vector<OpacityPoint>& points, float x) {
  if (points.empty()) return 1.0f;
  if (x <= points.front().x) return points.front().opacity;
  if (x >= points.back().x) return points.back().opacity;
  const auto upper = std::upper_bound(points.begin(), points.end(), x,
                                      [](float v, const OpacityPoint& p) { return v < p.x; });
  const OpacityPoint& hi = *upper;
  const OpacityPoint& lo = *(upper - 1);
  const float span = hi.x - lo.x;
  const float t = span > 0.0f ? (x - lo.x) / span : 1.0f;
  return lo.opacity + t * (hi.opacity - lo.opacity);
}

float ColorMap::opacity_at(float x) const {
  return interpolate_opacity(opacities, x);
}

ColorMap parse_paraview_colormap(const std::string& json_text, const std::string& source,
                                 const std::string& name) {
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::exception& e) {  // parse errors, and numbers out of range
    fail(ExitCode::usage, "{}: not valid JSON: {}", source, e.what());
  }
  if (doc.is_object()) doc = nlohmann::json::array({doc});
  if (!doc.is_array() || doc.empty())
    fail(ExitCode::usage, "{}: expected a ParaView preset (an object or an array of them)", source);

  const nlohmann::json* preset = nullptr;
  std::vector<std::string> names;
  for (const auto& entry : doc) {
    if (!entry.is_object()) fail(ExitCode::usage, "{}: a preset entry is not an object", source);
    // (value() would throw nlohmann's type error for a "Name" that is not a string.)
    const auto entry_field = entry.find("Name");
    if (entry_field != entry.end() && !entry_field->is_string())
      fail(ExitCode::usage, "{}: preset {}: \"Name\" is not a string", source, names.size());
    const std::string entry_name = entry.value("Name", std::string());
    names.push_back(entry_name);
    if (!preset && (name.empty() || entry_name == name)) preset = &entry;
  }
  if (!preset) {
    std::string known;
    for (const auto& n : names) known += (known.empty() ? "" : ", ") + ("\"" + n + "\"");
    fail(ExitCode::usage, "{}: no preset named \"{}\" (it has {})", source, name, known);
  }

  ColorMap map;
  map.name = preset->value("Name", std::string());
  const std::string where = fmt::format("{} (preset \"{}\")", source, map.name);
  const auto space = preset->find("ColorSpace");
  if (space != preset->end()) {
    if (!space->is_string()) fail(ExitCode::usage, "{}: \"ColorSpace\" is not a string", where);
    map.space = parse_color_space(space->get<std::string>(), where + " \"ColorSpace\"");
  }

  const std::vector<float> rgb = number_array(*preset, "RGBPoints", where);
  if (rgb.empty())
    fail(ExitCode::usage,
         "{}: has no \"RGBPoints\" (indexed/categorical presets are not supported)", where);
  if (rgb.size() % 4 != 0)
    fail(ExitCode::usage, "{}: \"RGBPoints\" has {} numbers, not a multiple of 4 (x, r, g, b)",
         where, rgb.size());
  for (size_t i = 0; i < rgb.size(); i += 4) {
    ColorPoint p{rgb[i], {rgb[i + 1], rgb[i + 2], rgb[i + 3]}};
    for (float c : {p.rgb.x, p.rgb.y, p.rgb.z})
      if (!(c >= 0.0f && c <= 1.0f))
        fail(ExitCode::usage, "{}: \"RGBPoints\" point {} has colour {} outside [0, 1]", where,
             i / 4, c);
    if (!std::isfinite(p.x))
      fail(ExitCode::usage, "{}: \"RGBPoints\" point {} has a non-finite position", where, i / 4);
    if (!map.colors.empty() && p.x < map.colors.back().x)
      fail(ExitCode::usage, "{}: \"RGBPoints\" positions decrease at point {}", where, i / 4);
    map.colors.push_back(p);
  }

  const std::vector<float> opacity = number_array(*preset, "Points", where);
  if (opacity.size() % 4 != 0)
    fail(ExitCode::usage,
         "{}: \"Points\" has {} numbers, not a multiple of 4 (x, opacity, midpoint, sharpness)",
         where, opacity.size());
  bool shaped = false;
  for (size_t i = 0; i < opacity.size(); i += 4) {
    const OpacityPoint p{opacity[i], opacity[i + 1]};
    if (!(p.opacity >= 0.0f && p.opacity <= 1.0f))
      fail(ExitCode::usage, "{}: \"Points\" point {} has opacity {} outside [0, 1]", where, i / 4,
           p.opacity);
    if (!map.opacities.empty() && p.x < map.opacities.back().x)
      fail(ExitCode::usage, "{}: \"Points\" positions decrease at point {}", where, i / 4);
    shaped = shaped || opacity[i + 2] != 0.5f || opacity[i + 3] != 0.0f;
    map.opacities.push_back(p);
  }
  if (shaped)
    spdlog::warn("{}: opacity midpoint/sharpness are not supported; opacity is piecewise linear",
                 where);
  return map;
}

ColorMap load_paraview_colormap(const std::string& path, const std::string& name) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(ExitCode::usage, "{}: cannot open colour map file", path);
  std::ostringstream text;
  text << in.rdbuf();
  return parse_paraview_colormap(text.str(), path, name);
}

}  // namespace hv
