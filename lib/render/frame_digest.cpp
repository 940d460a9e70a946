#include "render/frame_digest.h"

#include <fmt/format.h>

#include "hv_version.h"
#include "store/chunk_io.h"

namespace hv {
namespace {

using nlohmann::json;

json vec(const Vec3f& v) {
  return json::array({v.x, v.y, v.z});
}

// The parts whose differences are reported whole: their sub-keys mean nothing to a user.
bool reported_whole(const std::string& key) {
  return key == "camera" || key == "store" || key == "hv" || key == "renderer";
}

}  // namespace

json frame_recipe(const FrameRecipeInputs& in) {
  const Scene& scene = *in.scene;
  const TransferFunction& tf = scene.transfer_function;
  json colors = json::array();
  for (const ColorPoint& p : tf.colors.colors)
    colors.push_back(json::array({p.x, p.rgb.x, p.rgb.y, p.rgb.z}));
  const std::vector<OpacityPoint>& opacity_points =
      tf.opacity.empty() ? tf.colors.opacities : tf.opacity;
  json opacity = json::array();
  for (const OpacityPoint& p : opacity_points) opacity.push_back(json::array({p.x, p.opacity}));
  const CameraView& c = in.camera;
  json recipe = {
      {"hv", HV_VERSION_STRING},
      {"renderer", in.sources.renderer},
      {"store", in.sources.store},
      {"step", {{"index", in.step}, {"data", in.sources.step_data}}},
      {"field", in.field},
      {"image",
       {{"size", json::array({scene.width, scene.height})},
        {"background", json::array({scene.background.x, scene.background.y, scene.background.z,
                                    scene.background.w})}}},
      {"camera",
       {{"origin", vec(c.origin)},
        {"forward", vec(c.forward)},
        {"right", vec(c.right)},
        {"down", vec(c.down)},
        {"top_left", vec(c.top_left)}}},
      {"transfer_function",
       {{"range", json::array({in.range.lo, in.range.hi})},
        {"colors", colors},
        {"color_space", color_space_name(tf.colors.space)},
        {"opacity", opacity},
        {"units", tf.data_units ? "data" : "normalized"},
        {"unit_distance", in.unit_distance},
        {"table_entries", tf.table_entries}}},
      {"lighting",
       {{"enabled", scene.lighting.enabled},
        {"direction", vec(scene.lighting.direction)},
        {"ambient", scene.lighting.ambient},
        {"diffuse", scene.lighting.diffuse},
        {"specular", scene.lighting.specular},
        {"shininess", scene.lighting.shininess}}},
      {"sampling",
       {{"method", method_name(scene.method)},
        {"fine_samples_per_voxel", scene.fine_samples_per_voxel},
        {"coarse_samples_per_voxel", scene.coarse_samples_per_voxel},
        {"preintegration", scene.preintegration},
        {"preintegration_table_size", scene.preintegration_table_size},
        {"step_table_size", scene.step_table_size},
        {"tf_tolerance", scene.tf_tolerance},
        {"reference_step", scene.reference_step}}},
  };
  const Annotations& a = scene.annotations;
  if (a.any()) {
    recipe["annotations"] = {
        {"color_bar", a.color_bar},
        {"color_bar_title",
         a.color_bar ? (a.color_bar_title.empty() ? in.field : a.color_bar_title) : std::string()},
        {"title", a.title},
        {"label", in.label},
        {"font_size", a.font_size_for(scene.height)},
        {"text_color", vec(a.text_color)},
        {"font", a.font}};
  }
  return recipe;
}

std::string recipe_digest(const json& recipe) {
  const std::string text = recipe.dump();
  return fmt::format("{:016x}", xxhash64(text.data(), text.size()));
}

std::vector<std::string> recipe_differences(const json& before, const json& now) {
  std::vector<std::string> parts;
  auto differ = [&](const std::string& key) {
    const json a = before.contains(key) ? before[key] : json();
    const json b = now.contains(key) ? now[key] : json();
    if (a == b) return;
    if (a.is_object() && b.is_object() && !reported_whole(key)) {
      for (auto it = b.begin(); it != b.end(); ++it)
        if (!a.contains(it.key()) || a[it.key()] != it.value())
          parts.push_back(key + "." + it.key());
      for (auto it = a.begin(); it != a.end(); ++it)
        if (!b.contains(it.key())) parts.push_back(key + "." + it.key());
    } else {
      parts.push_back(key);
    }
  };
  std::vector<std::string> keys;
  for (auto it = now.begin(); it != now.end(); ++it) keys.push_back(it.key());
  for (auto it = before.begin(); it != before.end(); ++it)
    if (!now.contains(it.key())) keys.push_back(it.key());
  for (const std::string& key : keys) differ(key);
  return parts;
}

}  // namespace hv
