// Scene files: defaults, every key, the mapping to RenderSettings and CameraView, and each kind
// of error with its message (file, line, dotted key, what is wrong).
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "core/error.h"
#include "render/scene.h"

using namespace hv;
namespace fs = std::filesystem;

namespace {

const std::string kConfigs = std::string(HV_SOURCE_DIR) + "/configs";

// The message of the hv::Error(usage) that parsing `text` throws.
std::string scene_error(const std::string& text) {
  try {
    parse_scene(text, "shot.toml", kConfigs);
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::usage);
    return e.what();
  }
  FAIL("parsing succeeded: " << text);
  return {};
}

Box3f unit_box() {
  Box3f box;
  box.extend(Vec3f{-1, -1, -1});
  box.extend(Vec3f{1, 1, 1});
  return box;
}

}  // namespace

TEST_CASE("an empty scene has the documented defaults", "[scene]") {
  const Scene scene = parse_scene("", "empty.toml");
  CHECK(scene.source == "empty.toml");
  CHECK(scene.field.empty());
  CHECK(scene.width == 512);
  CHECK(scene.height == 512);
  CHECK(scene.background == Vec4f{0, 0, 0, 0});
  CHECK(scene.method == Method::multi_pass);
  CHECK(scene.fine_samples_per_voxel == 2.0f);
  CHECK(scene.coarse_samples_per_voxel == 10.0f);
  CHECK(scene.preintegration);
  CHECK(scene.preintegration_table_size == 1024);
  CHECK(scene.reference_step == 0.0f);
  CHECK(scene.frame_rate == 24.0);
  CHECK(scene.frame_count == 0);
  CHECK(scene.step_mode == StepMode::wrap);
  CHECK(scene.lighting.enabled);
  CHECK(scene.lighting.direction == Vec3f{0, 0, 0});  // headlight
  CHECK_FALSE(scene.camera.position.has_value());
  CHECK_FALSE(scene.camera.focal_point.has_value());
  CHECK(scene.camera.up == Vec3f{0, 0, 1});
  CHECK(scene.camera.view_angle == 30.0f);
  CHECK(scene.camera.keyframes.empty());
  CHECK_FALSE(scene.camera.orbit.has_value());
  CHECK(scene.transfer_function.colors.name == "Cool to Warm");
  CHECK_FALSE(scene.transfer_function.range.has_value());

  // Automatic range and unit distance come from the data.
  const RenderSettings s = scene.render_settings({2.0f, 6.0f}, unit_box());
  CHECK(s.method == Method::multi_pass);
  CHECK(s.tf_min == 2.0f);
  CHECK(s.tf_max == 6.0f);
  REQUIRE(s.transfer_function.size() == 1024);
  // The default ramp hides the lowest quarter and reaches opacity 0.5 at the top, over 1% of
  // the diagonal.
  CHECK(scene.transfer_function.default_opacity);
  CHECK(s.transfer_function.front().w == 0.0f);
  CHECK(s.transfer_function[200].w == 0.0f);  // below a quarter of the range
  CHECK(s.transfer_function[300].w > 0.0f);
  const float unit = 0.01f * length(Vec3f{2, 2, 2});
  CHECK(scene.unit_distance(unit_box()) == Approx(unit));
  CHECK(s.transfer_function.back().w == Approx(-std::log(0.5f) / unit).epsilon(1e-3));
}

TEST_CASE("the default opacity hides where the field mostly lies", "[scene]") {
  TransferFunction tf = TransferFunction::cool_to_warm();
  // Most values low (vorticity: a calm free stream): the ramp rises, hiding the low end.
  CHECK(orient_default_opacity(tf, {0.0f, 10.0f}, 1.0f));
  CHECK(tf.opacity.front().opacity == 0.0f);
  CHECK(tf.opacity.back().opacity == kDefaultOpacity);
  // Most values high (pressure: the free stream is its highest): the ramp falls.
  CHECK_FALSE(orient_default_opacity(tf, {-18.0f, 0.5f}, 0.45f));
  CHECK(tf.opacity.front().opacity == kDefaultOpacity);
  CHECK(tf.opacity.back().opacity == 0.0f);
  // A scene's own opacity is left alone.
  const Scene own = parse_scene("[transfer_function]\nopacity = [[0, 1], [1, 1]]\n", "o.toml");
  TransferFunction kept = own.transfer_function;
  CHECK_FALSE(kept.default_opacity);
  orient_default_opacity(kept, {0.0f, 1.0f}, 0.9f);
  CHECK(kept.opacity.front().opacity == 1.0f);
}

TEST_CASE("every scene key is read", "[scene]") {
  const std::string text = R"(
field = "vorticity"
[image]
width = 320
height = 200
background = [0.1, 0.2, 0.3, 0.5]
[camera]
position = [10, 0, 1]
focal_point = [0, 0, 1]
up = [0, 0, 2]
view_angle = 40
interpolation = "linear"
[[camera.keyframes]]
time = 0
position = [10, 0, 0]
[[camera.keyframes]]
time = 2.5
focal_point = [1, 1, 1]
up = [0, 1, 0]
view_angle = 20
[transfer_function]
colors = [[0, 0, 0, 0], [1, 1, 1, 1]]
color_space = "lab"
opacity = [[0, 0], [0.5, 0.25], [1, 1]]
range = [-1, 3]
unit_distance = 0.5
table_entries = 64
[lighting]
enabled = false
direction = [0, 0, -3]
ambient = 0.1
diffuse = 0.5
specular = 0.4
shininess = 16
[sampling]
method = "single"
fine_samples_per_voxel = 3
coarse_samples_per_voxel = 12.5
preintegration = false
preintegration_table_size = 128
step_table_size = 64
reference_step = 0.01
[animation]
frame_rate = 30
frames = 90
step_mode = "clamp"
)";
  const Scene s = parse_scene(text, "all.toml");
  CHECK(s.field == "vorticity");
  CHECK(s.width == 320);
  CHECK(s.height == 200);
  CHECK(s.background == Vec4f{0.1f, 0.2f, 0.3f, 0.5f});
  CHECK(*s.camera.position == Vec3f{10, 0, 1});
  CHECK(*s.camera.focal_point == Vec3f{0, 0, 1});
  CHECK(s.camera.up == Vec3f{0, 0, 2});
  CHECK(s.camera.view_angle == 40.0f);
  CHECK(s.camera.interpolation == Interpolation::linear);
  REQUIRE(s.camera.keyframes.size() == 2);
  CHECK(s.camera.keyframes[0].time == 0.0);
  CHECK(*s.camera.keyframes[0].position == Vec3f{10, 0, 0});
  CHECK_FALSE(s.camera.keyframes[0].focal_point.has_value());
  CHECK(s.camera.keyframes[1].time == 2.5);
  CHECK(*s.camera.keyframes[1].focal_point == Vec3f{1, 1, 1});
  CHECK(*s.camera.keyframes[1].up == Vec3f{0, 1, 0});
  CHECK(*s.camera.keyframes[1].view_angle == 20.0f);
  const TransferFunction& tf = s.transfer_function;
  CHECK(tf.colors.space == ColorSpace::lab);
  REQUIRE(tf.colors.colors.size() == 2);
  CHECK(tf.colors.colors[1].rgb == Vec3f{1, 1, 1});
  REQUIRE(tf.opacity.size() == 3);
  CHECK(tf.opacity[1].x == 0.5f);
  CHECK(tf.opacity[1].opacity == 0.25f);
  CHECK(tf.range->lo == -1.0f);
  CHECK(tf.range->hi == 3.0f);
  CHECK(tf.unit_distance == 0.5f);
  CHECK(tf.table_entries == 64);
  CHECK_FALSE(s.lighting.enabled);
  CHECK(s.lighting.direction.z == Approx(-1.0f));  // normalised
  CHECK(s.lighting.ambient == 0.1f);
  CHECK(s.lighting.diffuse == 0.5f);
  CHECK(s.lighting.specular == 0.4f);
  CHECK(s.lighting.shininess == 16.0f);
  CHECK(s.method == Method::single_pass);
  CHECK(s.fine_samples_per_voxel == 3.0f);
  CHECK(s.coarse_samples_per_voxel == 12.5f);
  CHECK_FALSE(s.preintegration);
  CHECK(s.preintegration_table_size == 128);
  CHECK(s.step_table_size == 64);
  CHECK(s.reference_step == 0.01f);
  CHECK(s.frame_rate == 30.0);
  CHECK(s.frame_count == 90);
  CHECK(s.step_mode == StepMode::clamp);

  const RenderSettings rs = s.render_settings({100.0f, 200.0f}, unit_box());
  CHECK(rs.tf_min == -1.0f);  // the scene's range wins over the data's
  CHECK(rs.tf_max == 3.0f);
  CHECK(rs.transfer_function.size() == 64);
  CHECK(rs.method == Method::single_pass);
  CHECK_FALSE(rs.preintegration);
  CHECK(rs.preintegration_table_size == 128);
  CHECK(rs.step_table_size == 64);
  CHECK(rs.fine_samples_per_voxel == 3.0f);
  CHECK(rs.coarse_samples_per_voxel == 12.5f);
  CHECK(rs.reference_step == 0.01f);
  CHECK_FALSE(rs.lighting.enabled);
  // Straight background in the file, premultiplied for the renderer.
  CHECK(rs.background.x == Approx(0.05f));
  CHECK(rs.background.z == Approx(0.15f));
  CHECK(rs.background.w == 0.5f);
  // The last opacity point (1 at x = 1) over the unit distance 0.5.
  CHECK(rs.transfer_function.back().w == Approx(-std::log(1e-5f) / 0.5f).epsilon(1e-3));

  const CameraView view = s.camera_view(30, unit_box());  // frame 30 at 30 fps: t = 1 s
  CHECK(view.width == 320);
  CHECK(view.height == 200);
  // Linear interpolation 40% of the way from keyframe 0 to keyframe 1 (position from key 0
  // and the base pose, focal point from the base pose and key 1).
  CHECK(view.origin.x == Approx(10.0f));
  CHECK(view.origin.z == Approx(0.4f));
}

TEST_CASE("image size, orbit, colormap file and headlight forms", "[scene]") {
  const Scene s = parse_scene(R"(
[image]
size = [64, 48]
background = [1, 1, 1]
[camera]
position = [0, -5, 0]
[camera.orbit]
center = [0, 0, 0]
axis = [0, 0, 1]
period = 8
start_angle = 90
[transfer_function]
colormap = "colormaps/hv_presets.json"
colormap_name = "hv Ice"
range = [0, 10]
[lighting]
direction = "headlight"
[sampling]
method = "reference"
)",
                              "forms.toml", kConfigs);
  CHECK(s.width == 64);
  CHECK(s.height == 48);
  CHECK(s.background == Vec4f{1, 1, 1, 1});  // alpha defaults to opaque when RGB is given
  REQUIRE(s.camera.orbit.has_value());
  CHECK(s.camera.orbit->period == 8.0);
  CHECK(s.camera.orbit->start_angle == 90.0);
  CHECK(*s.camera.orbit->axis == Vec3f{0, 0, 1});
  CHECK(s.transfer_function.colors.name == "hv Ice");
  CHECK(s.transfer_function.colors.space == ColorSpace::rgb);
  // The preset's own opacity points are used (normalised with its colour points).
  REQUIRE(s.transfer_function.colors.opacities.size() == 2);
  CHECK(s.transfer_function.opacity.empty());
  CHECK(s.transfer_function.colors.opacities[1].opacity == Approx(0.7f));
  CHECK(s.lighting.direction == Vec3f{0, 0, 0});
  CHECK(s.method == Method::reference);
  // start_angle 90 about +z takes (0, -5, 0) to (5, 0, 0).
  const CameraView view = s.camera_view(0, unit_box());
  CHECK(view.origin.x == Approx(5.0f));
  CHECK(view.origin.y == Approx(0.0f).margin(1e-5));
}

TEST_CASE("scene errors name the file, the line and the key", "[scene]") {
  using Catch::Contains;
  // Unknown keys, at the top and nested, with the line of the key and what is allowed.
  CHECK_THAT(scene_error("\n\nfeild = \"p\"\n"),
             Contains("shot.toml:3: feild: unknown key") && Contains("field"));
  CHECK_THAT(scene_error("[camera]\nview_angel = 3\n"),
             Contains("shot.toml:2: camera.view_angel: unknown key") && Contains("view_angle"));
  CHECK_THAT(scene_error("[camera.orbit]\nperiod = 1\nspin = 2\n"),
             Contains("shot.toml:3: camera.orbit.spin: unknown key"));
  CHECK_THAT(scene_error("[[camera.keyframes]]\ntime = 0\nzoom = 2\n"),
             Contains("shot.toml:3: camera.keyframes[0].zoom: unknown key"));
  // Out of range values.
  CHECK_THAT(scene_error("[camera]\nview_angle = 200\n"),
             Contains("shot.toml:2: camera.view_angle: 200 is out of range (0, 180)"));
  CHECK_THAT(scene_error("[image]\nwidth = 0\n"),
             Contains("shot.toml:2: image.width: 0 is out of range [1, 32768]"));
  CHECK_THAT(scene_error("[image]\nbackground = [0, 0, 2]\n"),
             Contains("image.background: 2 is out of range [0, 1]"));
  CHECK_THAT(scene_error("[sampling]\nfine_samples_per_voxel = 0\n"),
             Contains("sampling.fine_samples_per_voxel: 0 is out of range (0, 1000]"));
  CHECK_THAT(scene_error("[lighting]\nshininess = 0.5\n"),
             Contains("lighting.shininess: 0.5 is out of range [1, 10000]"));
  CHECK_THAT(scene_error("[transfer_function]\nopacity = [[0, 0], [1, 1.5]]\n"),
             Contains("transfer_function.opacity[1]: value 1.5 is out of range [0, 1]"));
  CHECK_THAT(scene_error("[transfer_function]\nrange = [3, 3]\n"),
             Contains("transfer_function.range: [3, 3] is empty"));
  CHECK_THAT(scene_error("[animation]\nframe_rate = -1\n"),
             Contains("animation.frame_rate: -1 is out of range (0, 1000]"));
  // Integers past what a double holds exactly are numbers too (a fuzzing finding: they were
  // read as nothing), alone and in arrays.
  CHECK_THAT(scene_error("[camera]\nview_angle = 5555555555555555555\n"),
             Contains("camera.view_angle: ") && Contains("is out of range (0, 180)"));
  CHECK_THAT(scene_error("[transfer_function]\ncolors = [[0.0, 0.0, 0.2, 5555555555555555555]]\n"),
             Contains("transfer_function.colors"));
  // Wrong types and shapes.
  CHECK_THAT(scene_error("field = 3\n"), Contains("shot.toml:1: field: expected a string"));
  CHECK_THAT(scene_error("[camera]\nposition = [1, 2]\n"),
             Contains("camera.position: expected an array of 3 numbers"));
  CHECK_THAT(scene_error("[camera]\nup = [0, 0, 0]\n"),
             Contains("camera.up: must not be the zero vector"));
  CHECK_THAT(scene_error("camera = 5\n"), Contains("camera: expected a table"));
  CHECK_THAT(scene_error("[image]\nwidth = 1.5\n"), Contains("image.width: expected an integer"));
  CHECK_THAT(scene_error("[sampling]\npreintegration = 1\n"),
             Contains("sampling.preintegration: expected true or false"));
  CHECK_THAT(scene_error("[sampling]\nstep_table_size = 1\n"),
             Contains("sampling.step_table_size: 1 is neither 0 (off) nor 2 or more"));
  CHECK_THAT(scene_error("[transfer_function]\ncolors = [[0, 1, 1]]\n"),
             Contains("transfer_function.colors[0]: expected an array of 4 numbers"));
  // Names from closed sets.
  CHECK_THAT(scene_error("[sampling]\nmethod = \"fast\"\n"),
             Contains("shot.toml:2: sampling.method: method \"fast\" is not one of single, multi, "
                      "reference"));
  CHECK_THAT(scene_error("[animation]\nstep_mode = \"loop\"\n"),
             Contains("animation.step_mode: \"loop\" is not one of wrap, clamp"));
  CHECK_THAT(scene_error("[transfer_function]\ncolor_space = \"xyz\"\n"),
             Contains("transfer_function.color_space: colour space \"xyz\""));
  // Combinations that contradict each other.
  CHECK_THAT(scene_error("[camera]\nposition = [1, 1, 1]\nfocal_point = [1, 1, 1]\n"),
             Contains("camera.focal_point: equals camera.position"));
  CHECK_THAT(scene_error("[[camera.keyframes]]\ntime = 1\n[[camera.keyframes]]\ntime = 1\n"),
             Contains("shot.toml:3: camera.keyframes[1].time: 1 does not follow"));
  CHECK_THAT(scene_error("[[camera.keyframes]]\nposition = [1, 1, 1]\n"),
             Contains("camera.keyframes[0]: a keyframe needs a time"));
  CHECK_THAT(scene_error("[[camera.keyframes]]\ntime = 0\n[camera.orbit]\nperiod = 3\n"),
             Contains("camera.orbit: a camera has keyframes or an orbit, not both"));
  CHECK_THAT(scene_error("[transfer_function]\ncolormap = \"colormaps/cool_to_warm.json\"\n"
                         "colors = [[0, 1, 1, 1]]\n"),
             Contains("transfer_function.colors: give colormap or colors, not both"));
  CHECK_THAT(scene_error("[transfer_function]\ncolors = [[1, 0, 0, 0], [0, 1, 1, 1]]\n"),
             Contains("transfer_function.colors[1]: position 0 is below the previous"));
  CHECK_THAT(scene_error("[image]\nsize = [4, 4]\nwidth = 3\n"),
             Contains("image.size: give either size or width/height"));
  // Referenced files and TOML syntax.
  CHECK_THAT(scene_error("[transfer_function]\ncolormap = \"colormaps/none.json\"\n"),
             Contains("none.json: cannot open colour map file"));
  CHECK_THAT(scene_error("[transfer_function]\ncolormap = \"colormaps/cool_to_warm.json\"\n"
                         "colormap_name = \"Jet\"\n"),
             Contains("no preset named \"Jet\"") && Contains("\"Cool to Warm\""));
  CHECK_THAT(scene_error("[camera\nposition = [1, 2, 3]\n"), Contains("shot.toml:1: "));
  CHECK_THAT(scene_error("[camera]\nview_angle = 30\nview_angle = 40\n"),
             Contains("shot.toml:3: "));
}

TEST_CASE("load_scene resolves colour maps beside the scene and names a missing file", "[scene]") {
  const fs::path dir = fs::path(HV_TEST_BINARY_DIR) / "test_out" / "scene_load";
  fs::remove_all(dir);
  fs::create_directories(dir / "maps");
  fs::copy_file(kConfigs + "/colormaps/cool_to_warm.json", dir / "maps" / "cw.json");
  {
    std::ofstream out(dir / "shot.toml");
    out << "[transfer_function]\ncolormap = \"maps/cw.json\"\n";
  }
  const Scene s = load_scene((dir / "shot.toml").string());
  CHECK(s.transfer_function.colors.space == ColorSpace::diverging);
  CHECK(s.transfer_function.colors.colors.size() == 3);
  // No opacity in the preset: the default ramp.
  CHECK(s.transfer_function.default_opacity);
  CHECK(s.transfer_function.opacity.size() == default_opacity_ramp(true).size());
  const std::string missing = (dir / "absent.toml").string();
  CHECK_THROWS_WITH(load_scene(missing), Catch::Contains(missing));
}

TEST_CASE("every shipped scene in configs/ parses", "[scene]") {
  int scenes = 0;
  for (const auto& entry : fs::directory_iterator(kConfigs)) {
    if (entry.path().extension() != ".toml") continue;
    INFO(entry.path().string());
    const Scene s = load_scene(entry.path().string());
    CHECK(s.width > 0);
    ++scenes;
  }
  CHECK(scenes >= 3);
}
