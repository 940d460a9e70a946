// ParaView colour map presets, colour-space interpolation and the transfer-function table.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "core/error.h"
#include "image/image_output.h"
#include "render/colormap.h"
#include "render/transfer_function.h"

using namespace hv;

namespace {

const std::string kConfigs = std::string(HV_SOURCE_DIR) + "/configs";

void check_rgb(const Vec3f& got, const Vec3f& want, float margin) {
  CHECK(got.x == Approx(want.x).margin(margin));
  CHECK(got.y == Approx(want.y).margin(margin));
  CHECK(got.z == Approx(want.z).margin(margin));
}

std::string colormap_error(const std::string& json) {
  try {
    parse_paraview_colormap(json, "map.json");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::usage);
    return e.what();
  }
  FAIL("parsing succeeded: " << json);
  return {};
}

}  // namespace

TEST_CASE("ParaView preset JSON: points, colour space, opacity, choice by name",
          "[scene][colormap]") {
  const std::string json = R"([
    {"Name": "A", "ColorSpace": "RGB", "RGBPoints": [-2, 0, 0, 0,  2, 1, 0.5, 0]},
    {"Name": "B", "ColorSpace": "HSV", "RGBPoints": [0, 1, 0, 0,  1, 0, 0, 1],
     "Points": [0, 0, 0.5, 0,  0.25, 0.5, 0.5, 0,  1, 1, 0.5, 0]}
  ])";
  const ColorMap a = parse_paraview_colormap(json, "map.json");
  CHECK(a.name == "A");
  CHECK(a.space == ColorSpace::rgb);
  REQUIRE(a.colors.size() == 2);
  CHECK(a.x_min() == -2.0f);
  CHECK(a.x_max() == 2.0f);
  check_rgb(a.color_at(0.0f), {0.5f, 0.25f, 0.0f}, 1e-6f);
  check_rgb(a.color_at(-9.0f), {0, 0, 0}, 0.0f);  // clamped outside
  check_rgb(a.color_at(9.0f), {1, 0.5f, 0}, 0.0f);
  CHECK(a.opacity_at(0.3f) == 1.0f);  // no opacity points: opaque

  const ColorMap b = parse_paraview_colormap(json, "map.json", "B");
  CHECK(b.space == ColorSpace::hsv);
  REQUIRE(b.opacities.size() == 3);
  CHECK(b.opacity_at(0.125f) == Approx(0.25f));
  CHECK(b.opacity_at(0.625f) == Approx(0.75f));
  // HSV from red to blue goes the short way, through magenta.
  check_rgb(b.color_at(0.5f), {1.0f, 0.0f, 1.0f}, 1e-5f);

  // A single preset object (not in an array) is accepted too.
  const ColorMap single =
      parse_paraview_colormap(R"({"Name": "S", "RGBPoints": [0, 1, 1, 1]})", "s.json");
  CHECK(single.colors.size() == 1);
  check_rgb(single.color_at(0.7f), {1, 1, 1}, 0.0f);
}

TEST_CASE("malformed presets are named errors", "[scene][colormap]") {
  using Catch::Contains;
  CHECK_THAT(colormap_error("[{\"Name\": \"X\"]"), Contains("map.json: not valid JSON"));
  CHECK_THAT(colormap_error("[]"), Contains("map.json: expected a ParaView preset"));
  CHECK_THAT(colormap_error(R"([{"Name": "X", "IndexedColors": [1, 0, 0]}])"),
             Contains("map.json (preset \"X\"): has no \"RGBPoints\""));
  CHECK_THAT(colormap_error(R"([{"Name": "X", "RGBPoints": [0, 1, 1]}])"),
             Contains("\"RGBPoints\" has 3 numbers, not a multiple of 4"));
  CHECK_THAT(colormap_error(R"([{"Name": "X", "RGBPoints": [1, 0, 0, 0, 0, 1, 1, 1]}])"),
             Contains("\"RGBPoints\" positions decrease at point 1"));
  CHECK_THAT(colormap_error(R"([{"Name": "X", "RGBPoints": [0, 0, 2, 0]}])"),
             Contains("point 0 has colour 2 outside [0, 1]"));
  CHECK_THAT(colormap_error(R"([{"Name": "X", "RGBPoints": [0, 0, "a", 0]}])"),
             Contains("\"RGBPoints\" holds a non-number"));
  CHECK_THAT(colormap_error(R"([{"Name": "X", "ColorSpace": "Step", "RGBPoints": [0, 0, 0, 0]}])"),
             Contains("colour space \"Step\" is not one of"));
  CHECK_THAT(
      colormap_error(R"([{"Name": "X", "RGBPoints": [0, 0, 0, 0], "Points": [0, 2, 0.5, 0]}])"),
      Contains("\"Points\" point 0 has opacity 2 outside [0, 1]"));
  // A fuzzing finding: a "Name" that is not a string escaped as nlohmann's type error.
  CHECK_THAT(colormap_error(R"([{"Name": [0.0, 0.23], "RGBPoints": [0, 0, 0, 0]}])"),
             Contains("map.json: preset 0: \"Name\" is not a string"));
  CHECK_THROWS_WITH(
      parse_paraview_colormap(R"([{"Name": "X", "RGBPoints": [0, 0, 0, 0]}])", "map.json", "Y"),
      Contains("no preset named \"Y\" (it has \"X\")"));
}

TEST_CASE("Lab and Msh conversions round-trip and hit known values", "[scene][colormap]") {
  const Vec3f white = rgb_to_lab({1, 1, 1});
  CHECK(white.x == Approx(100.0f).margin(0.01f));
  CHECK(white.y == Approx(0.0f).margin(0.05f));
  CHECK(white.z == Approx(0.0f).margin(0.05f));
  const Vec3f red = rgb_to_lab({1, 0, 0});  // CIE L*a*b* of sRGB red: (53.2, 80.1, 67.2)
  CHECK(red.x == Approx(53.24f).margin(0.1f));
  CHECK(red.y == Approx(80.09f).margin(0.3f));
  CHECK(red.z == Approx(67.20f).margin(0.3f));
  for (const Vec3f& c :
       {Vec3f{0.2f, 0.4f, 0.6f}, Vec3f{0.9f, 0.1f, 0.3f}, Vec3f{0.5f, 0.5f, 0.5f}}) {
    check_rgb(lab_to_rgb(rgb_to_lab(c)), c, 2e-3f);
    check_rgb(lab_to_rgb(msh_to_lab(lab_to_msh(rgb_to_lab(c)))), c, 2e-3f);
    check_rgb(hsv_to_rgb(rgb_to_hsv(c)), c, 1e-5f);
  }
}

TEST_CASE("diverging interpolation passes through Moreland's white", "[scene][colormap]") {
  // Moreland's cool-to-warm end points: the midpoint of the Msh blend is the unsaturated
  // colour of M = 88, which is the 0.865 grey of ParaView's three-point preset.
  const Vec3f blue{0.231373f, 0.298039f, 0.752941f}, red{0.705882f, 0.0156863f, 0.14902f};
  check_rgb(interpolate_color(blue, red, 0.5f, ColorSpace::diverging), {0.865f, 0.865f, 0.865f},
            3e-3f);
  check_rgb(interpolate_color(blue, red, 0.0f, ColorSpace::diverging), blue, 3e-3f);
  check_rgb(interpolate_color(blue, red, 1.0f, ColorSpace::diverging), red, 3e-3f);
  // The shipped preset agrees with its own two-point blend at a quarter.
  const ColorMap shipped = load_paraview_colormap(kConfigs + "/colormaps/cool_to_warm.json");
  CHECK(shipped.space == ColorSpace::diverging);
  const Vec3f quarter = shipped.color_at(0.25f);
  CHECK(quarter.z > quarter.x);  // still on the cool side
  check_rgb(quarter, interpolate_color(blue, red, 0.25f * 2.0f * 0.5f, ColorSpace::diverging),
            0.08f);
  // Lab blends of black and white stay grey and are perceptually (not RGB-) halfway.
  const Vec3f mid = interpolate_color({0, 0, 0}, {1, 1, 1}, 0.5f, ColorSpace::lab);
  CHECK(mid.x == Approx(mid.z).margin(1e-3f));
  CHECK(rgb_to_lab(mid).x == Approx(50.0f).margin(0.1f));
}

TEST_CASE("the transfer-function table: linear colour, extinction from opacity",
          "[scene][colormap]") {
  TransferFunction tf;
  tf.colors.colors = {{0.0f, {0, 0, 0}}, {1.0f, {1, 1, 1}}};
  tf.opacity = {{0.0f, 0.0f}, {1.0f, 0.5f}};
  tf.table_entries = 3;
  const std::vector<Vec4f> table = sample_transfer_function(tf, {10.0f, 20.0f}, 2.0f);
  REQUIRE(table.size() == 3);
  CHECK(table[0] == Vec4f{0, 0, 0, 0});
  // Entry 1 sits at value 15: display grey 0.5 becomes linear 0.214; opacity 0.25 over the
  // unit distance 2 becomes extinction -ln(0.75)/2, so a slab of thickness 2 has opacity 0.25.
  CHECK(table[1].x == Approx(srgb_to_linear(0.5f)));
  CHECK(table[1].x == Approx(0.21404f).margin(1e-4));
  CHECK(table[1].w == Approx(-std::log(0.75f) / 2.0f));
  CHECK(1.0f - std::exp(-table[1].w * 2.0f) == Approx(0.25f));
  CHECK(table[2].w == Approx(-std::log(0.5f) / 2.0f));

  // In data units the points are values: the colour ramp from 12 to 14 saturates by 15.
  TransferFunction data = tf;
  data.data_units = true;
  data.colors.colors = {{12.0f, {0, 0, 0}}, {14.0f, {1, 1, 1}}};
  data.opacity = {{12.0f, 1.0f}};
  const std::vector<Vec4f> dt = sample_transfer_function(data, {10.0f, 20.0f}, 1.0f);
  CHECK(dt[0].x == 0.0f);
  CHECK(dt[1].x == Approx(1.0f));
  CHECK(dt[1].w == Approx(-std::log(1e-5f)).epsilon(1e-3));  // opacity 1: large but finite

  // A preset spanning [-2, 2] is rescaled onto [0, 1].
  ColorMap map;
  map.colors = {{-2.0f, {0, 0, 0}}, {2.0f, {1, 1, 1}}};
  map.opacities = {{-2.0f, 0.0f}, {0.0f, 1.0f}};
  const ColorMap normal = normalized_colormap(map);
  CHECK(normal.colors[0].x == 0.0f);
  CHECK(normal.colors[1].x == 1.0f);
  CHECK(normal.opacities[1].x == 0.5f);

  // Ranges: the scene's wins; a constant or non-finite data range is widened.
  CHECK(resolve_range(tf, {1.0f, 2.0f}).lo == 1.0f);
  const ScalarRange flat = resolve_range(tf, {5.0f, 5.0f});
  CHECK(flat.lo < 5.0f);
  CHECK(flat.hi > 5.0f);
  const ScalarRange bad = resolve_range(tf, {NAN, 1.0f});
  CHECK(bad.lo == 0.0f);
  CHECK(bad.hi == 1.0f);
  tf.range = ScalarRange{-1.0f, 1.0f};
  CHECK(resolve_range(tf, {1.0f, 2.0f}).hi == 1.0f);
}
