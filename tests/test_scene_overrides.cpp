// --set KEY=VALUE read and checked like the scene file, colour maps by name, the [annotations]
// and camera.frame_on keys, and the resolved scene printed back as TOML.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "render/colormap_presets.h"
#include "render/scene.h"
#include "render/scene_toml.h"
#include "tool_run.h"

using namespace hv;
namespace fs = std::filesystem;
using Catch::Contains;
using Catch::StartsWith;

namespace {

Scene with(const std::vector<std::string>& sets, const std::string& text = "") {
  return parse_scene(text, "shot.toml", ".", sets);
}

std::string error_of(const std::vector<std::string>& sets, const std::string& text = "") {
  try {
    with(sets, text);
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::usage);
    return e.what();
  }
  FAIL("accepted");
  return {};
}

}  // namespace

TEST_CASE("the set flag overrides any scene key with a TOML value", "[scene][set]") {
  const Scene s = with({"image.size=[64, 48]", "camera.view_angle=25", "field=pressure",
                        "lighting.enabled=false", "transfer_function.opacity=[[0, 0], [1, 0.5]]",
                        "animation.step_mode=\"clamp\"", "camera.orbit.period=4"},
                       "field = \"density\"\n[image]\nsize = [10, 10]\n");
  CHECK(s.width == 64);
  CHECK(s.height == 48);
  CHECK(s.camera.view_angle == 25.0f);
  CHECK(s.field == "pressure");  // a bare word is a string, and replaces the file's
  CHECK_FALSE(s.lighting.enabled);
  REQUIRE(s.transfer_function.opacity.size() == 2);
  CHECK(s.transfer_function.opacity[1].opacity == 0.5f);
  CHECK(s.step_mode == StepMode::clamp);
  REQUIRE(s.camera.orbit);  // tables are made on the way
  CHECK(s.camera.orbit->period == 4.0);
  // Later ones win.
  CHECK(with({"camera.view_angle=25", "camera.view_angle=40"}).camera.view_angle == 40.0f);
}

TEST_CASE("a bad --set is named by the --set, as a bad key is by its line", "[scene][set]") {
  CHECK_THAT(error_of({"camera.view_angle=200"}),
             StartsWith("--set camera.view_angle=200: camera.view_angle: 200 is out of range"));
  CHECK_THAT(error_of({"camera.view_angel=30"}),
             StartsWith("--set camera.view_angel=30: camera.view_angel: unknown key (did you "
                        "mean view_angle?)"));
  CHECK_THAT(error_of({"image.size=[0, 4]"}), StartsWith("--set image.size=[0, 4]: image.size"));
  CHECK_THAT(error_of({"image.size"}), Contains("expected KEY=VALUE"));
  CHECK_THAT(error_of({"image..size=1"}), Contains("is not a dotted scene key"));
  CHECK_THAT(error_of({"image.size=[1, 2"}), Contains("the value is not TOML"));
  CHECK_THAT(error_of({"field.name=x"}, "field = \"p\"\n"),
             Contains("field is a value, not a table"));
  // The file's own errors still name the file and line.
  CHECK_THAT(error_of({}, "[camera]\nview_angle = 0\n"),
             StartsWith("shot.toml:2: camera.view_angle: 0 is out of range"));
  CHECK_THAT(error_of({}, "[camera]\nvew_angle = 1\n"), Contains("did you mean view_angle?"));
}

TEST_CASE("colour maps by name: the presets users know, without a file", "[scene][colormap]") {
  const std::vector<std::string> names = colormap_preset_names();
  for (const char* expected : {"Viridis (matplotlib)", "Inferno (matplotlib)", "Magma (matplotlib)",
                               "Plasma (matplotlib)", "Cividis", "Turbo", "Cool to Warm",
                               "Rainbow Uniform", "Black-Body Radiation", "Jet", "X Ray"}) {
    INFO(expected);
    CHECK(std::find(names.begin(), names.end(), expected) != names.end());
    CHECK(colormap_preset(expected, "test").colors.size() >= 2);
  }
  // Found the way users write them.
  CHECK(colormap_preset("viridis", "t").name == "Viridis (matplotlib)");
  CHECK(colormap_preset("Black-Body", "t").name == "Black-Body Radiation");
  CHECK(colormap_preset("xray", "t").name == "X Ray");
  CHECK(colormap_preset("cool to warm", "t").name == "Cool to Warm");
  // Viridis runs from its dark purple to its yellow (matplotlib's end points).
  const ColorMap viridis = colormap_preset("Viridis", "t");
  CHECK(viridis.color_at(viridis.x_min()).x == Approx(0.267004f));
  CHECK(viridis.color_at(viridis.x_max()).y == Approx(0.906157f).margin(1e-5));
  CHECK_THROWS_WITH(colormap_preset("viridsi", "where"),
                    StartsWith("where: no colour map preset named \"viridsi\" (did you mean"));

  const Scene s = with({"transfer_function.colormap_name=Inferno"});
  CHECK(s.transfer_function.colormap_name == "Inferno (matplotlib)");
  CHECK(s.transfer_function.colors.x_min() == 0.0f);
  CHECK(s.transfer_function.colors.x_max() == 1.0f);
  CHECK_FALSE(s.transfer_function.opacity.empty());  // the default ramp
  // Over a scene that names its own file, a name the file lacks but hv ships is the preset.
  const std::string configs = std::string(HV_SOURCE_DIR) + "/configs";
  const Scene demo =
      load_scene(configs + "/turbine_orbit.toml", {"transfer_function.colormap_name=Turbo"});
  CHECK(demo.transfer_function.colormap_name == "Turbo");
  CHECK_THAT(error_of({"transfer_function.colormap_name=Nope"}),
             StartsWith("--set transfer_function.colormap_name=Nope: "
                        "transfer_function.colormap_name: no colour map preset"));
}

TEST_CASE("the annotations table and camera.frame_on are read and checked",
          "[scene][annotations]") {
  const Scene s = parse_scene(R"(
[camera]
frame_on = "near_body"
[annotations]
color_bar = true
title = "Turbine"
label = "t = {time:.2f} s, step {step}"
font_size = 20
text_color = [1, 1, 0]
)",
                              "a.toml");
  CHECK(s.framing == Framing::near_body);
  CHECK(s.annotations.color_bar);
  CHECK(s.annotations.title == "Turbine");
  CHECK(s.annotations.font_size_for(100) == 20);
  CHECK(format_frame_label(s.annotations.label, 1.256, 3, 9, "p") == "t = 1.26 s, step 3");
  CHECK(Scene{}.framing == Framing::visible);
  CHECK_FALSE(Scene{}.annotations.any());
  CHECK(Annotations{}.font_size_for(384) == 12);
  CHECK_THAT(error_of({"annotations.label=\"{tme}\""}),
             StartsWith("--set annotations.label=\"{tme}\": annotations.label: \"{tme}\" is not "
                        "a label template"));
  CHECK_THAT(error_of({"camera.frame_on=\"all\""}), Contains("not one of visible, near_body"));
  CHECK_THAT(error_of({"annotations.text_color=[2, 0, 0]"}), Contains("out of range [0, 1]"));
}

// The TOML's settings, without its comments (which say where values came from).
std::string without_comments(const std::string& text) {
  std::istringstream in(text);
  std::string line, out;
  while (std::getline(in, line))
    if (line.find_first_not_of(' ') == std::string::npos ||
        line[line.find_first_not_of(' ')] != '#')
      out += line + "\n";
  return out;
}

TEST_CASE("the resolved scene prints as TOML that reads back to the same scene", "[scene]") {
  Scene s = with({"transfer_function.colormap_name=Viridis", "annotations.color_bar=true",
                  "annotations.label=\"step {step}\"", "camera.orbit.period=3",
                  "lighting.direction=[0, 0, 1]"});
  ResolvedScene r;
  r.field = "pressure";
  r.base_pose = s.camera.base_pose(Box3f{{-1, -1, -1}, {1, 1, 1}});
  r.range = {0.25f, 0.75f};
  r.unit_distance = 0.125f;
  const std::string text = scene_to_toml(s, r);
  CHECK_THAT(text, Contains("colormap_name = \"Viridis (matplotlib)\""));
  CHECK_THAT(text, Contains("range = [0.25, 0.75]"));
  const Scene back = parse_scene(text, "printed.toml");
  CHECK(back.field == "pressure");
  CHECK(back.transfer_function.range->lo == 0.25f);
  CHECK(back.transfer_function.unit_distance == 0.125f);
  CHECK(*back.camera.position == r.base_pose.position);
  CHECK(back.annotations.label == "step {step}");
  CHECK(back.camera.orbit->period == 3.0);
  CHECK(back.lighting.direction == s.lighting.direction);
  // Printing what was read back gives the same text (nothing is lost on the way).
  ResolvedScene again = r;
  again.base_pose = back.camera.base_pose(Box3f{});
  CHECK(without_comments(scene_to_toml(back, again)) == without_comments(text));
}
