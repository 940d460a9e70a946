#include "render/scene_toml.h"

#include <fmt/format.h>

namespace hv {
namespace {

// Shortest round-trip numbers, so that the text re-reads as the same floats.
std::string num(double v) {
  return fmt::format("{}", v);
}
std::string vec(const Vec3f& v) {
  return fmt::format("[{}, {}, {}]", num(v.x), num(v.y), num(v.z));
}
std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

}  // namespace

std::string scene_to_toml(const Scene& scene, const ResolvedScene& r) {
  std::string t;
  auto line = [&](const std::string& key, const std::string& value) {
    t += key + " = " + value + "\n";
  };
  t += "# " + scene.source + ", resolved (automatic values filled in)\n";
  line("field", quoted(r.field));

  t += "\n[image]\n";
  line("size", fmt::format("[{}, {}]", scene.width, scene.height));
  line("background",
       fmt::format("[{}, {}, {}, {}]", num(scene.background.x), num(scene.background.y),
                   num(scene.background.z), num(scene.background.w)));

  const CameraPath& cam = scene.camera;
  t += "\n[camera]\n";
  t += fmt::format("# framed on: {}\n",
                   cam.position ? "the scene's position" : framing_name(scene.framing));
  line("position", vec(r.base_pose.position));
  line("focal_point", vec(r.base_pose.focal_point));
  line("up", vec(cam.up));
  line("view_angle", num(cam.view_angle));
  line("interpolation", cam.interpolation == Interpolation::linear ? "\"linear\"" : "\"smooth\"");
  line("frame_on", quoted(framing_name(scene.framing)));
  if (cam.orbit) {
    t += "\n[camera.orbit]\n";
    if (cam.orbit->center) line("center", vec(*cam.orbit->center));
    if (cam.orbit->axis) line("axis", vec(*cam.orbit->axis));
    line("period", num(cam.orbit->period));
    line("start_angle", num(cam.orbit->start_angle));
  }
  for (const CameraKeyframe& key : cam.keyframes) {
    t += "\n[[camera.keyframes]]\n";
    line("time", num(key.time));
    if (key.position) line("position", vec(*key.position));
    if (key.focal_point) line("focal_point", vec(*key.focal_point));
    if (key.up) line("up", vec(*key.up));
    if (key.view_angle) line("view_angle", num(*key.view_angle));
  }

  const TransferFunction& tf = scene.transfer_function;
  t += "\n[transfer_function]\n";
  if (!tf.colormap_name.empty()) {
    if (!tf.colormap_file.empty()) line("colormap", quoted(tf.colormap_file));
    line("colormap_name", quoted(tf.colormap_name));
  } else {
    std::string points;
    for (const ColorPoint& p : tf.colors.colors)
      points += fmt::format("{}[{}, {}, {}, {}]", points.empty() ? "" : ", ", num(p.x),
                            num(p.rgb.x), num(p.rgb.y), num(p.rgb.z));
    line("colors", "[" + points + "]");
  }
  line("color_space", quoted(color_space_name(tf.colors.space)));
  const std::vector<OpacityPoint>& opacity = tf.opacity.empty() ? tf.colors.opacities : tf.opacity;
  if (!opacity.empty()) {
    std::string points;
    for (const OpacityPoint& p : opacity)
      points += fmt::format("{}[{}, {}]", points.empty() ? "" : ", ", num(p.x), num(p.opacity));
    line("opacity", "[" + points + "]");
  }
  line("units", tf.data_units ? "\"data\"" : "\"normalized\"");
  line("range", fmt::format("[{}, {}]", num(r.range.lo), num(r.range.hi)));
  line("unit_distance", num(r.unit_distance));
  line("table_entries", std::to_string(tf.table_entries));

  const Lighting& l = scene.lighting;
  t += "\n[lighting]\n";
  line("enabled", l.enabled ? "true" : "false");
  line("direction", l.direction == Vec3f{0, 0, 0} ? "\"headlight\"" : vec(l.direction));
  line("ambient", num(l.ambient));
  line("diffuse", num(l.diffuse));
  line("specular", num(l.specular));
  line("shininess", num(l.shininess));

  t += "\n[sampling]\n";
  line("method", quoted(method_name(scene.method)));
  line("fine_samples_per_voxel", num(scene.fine_samples_per_voxel));
  line("coarse_samples_per_voxel", num(scene.coarse_samples_per_voxel));
  line("preintegration", scene.preintegration ? "true" : "false");
  line("preintegration_table_size", std::to_string(scene.preintegration_table_size));
  line("step_table_size", std::to_string(scene.step_table_size));
  line("reference_step", num(scene.reference_step));

  t += "\n[animation]\n";
  line("frame_rate", num(scene.frame_rate));
  line("frames", std::to_string(scene.frame_count));
  line("step_mode", quoted(step_mode_name(scene.step_mode)));

  const Annotations& a = scene.annotations;
  t += "\n[annotations]\n";
  line("color_bar", a.color_bar ? "true" : "false");
  line("color_bar_title", quoted(a.color_bar_title));
  line("title", quoted(a.title));
  line("label", quoted(a.label));
  line("font_size", std::to_string(a.font_size));
  line("text_color", vec(a.text_color));
  line("font", quoted(a.font));
  return t;
}

}  // namespace hv
