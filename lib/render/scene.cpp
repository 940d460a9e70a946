#include "render/scene.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <regex>
#include <sstream>

#include <toml++/toml.h>

#include "core/error.h"
#include "core/suggest.h"
#include "render/colormap_presets.h"
#include "render/scene_overrides.h"

namespace hv {
namespace {

namespace fs = std::filesystem;

// Reads one scene's TOML tree with the file name and line in every message.
class SceneReader {
 public:
  SceneReader(std::string source, std::string base_dir)
      : source_(std::move(source)), base_dir_(std::move(base_dir)) {}

  // The --set a value came from ("--set image.size=[0, 4]"), or empty for the file's values.
  static std::string override_of(const toml::node* node) {
    if (!node || !node->source().path) return {};
    const std::string& path = *node->source().path;
    return path.rfind(kSetSourcePrefix, 0) == 0 ? path : std::string();
  }

  // "shot.toml:12: " for the file's values, "--set camera.view_angle=200: " for an override's.
  std::string origin(const toml::node* node, int line) const {
    const std::string set = override_of(node);
    if (!set.empty()) return set + ": ";
    if (line > 0) return fmt::format("{}:{}: ", source_, line);
    return source_ + ": ";
  }

  [[noreturn]] void error(const toml::node* node, const std::string& key,
                          const std::string& what) const {
    fail(ExitCode::usage, "{}{}: {}",
         origin(node, node ? static_cast<int>(node->source().begin.line) : 0), key, what);
  }

  // Every key of `table` must be one of `known`.
  void check_keys(const toml::table& table, const std::string& prefix,
                  std::initializer_list<const char*> known) const {
    for (auto&& [key, node] : table) {
      bool found = false;
      for (const char* k : known) found = found || key.str() == k;
      if (found) continue;
      std::string list;
      std::vector<std::string> names;
      for (const char* k : known) {
        list += (list.empty() ? "" : ", ") + std::string(k);
        names.emplace_back(k);
      }
      const std::string name =
          prefix.empty() ? std::string(key.str()) : prefix + "." + std::string(key.str());
      fail(ExitCode::usage, "{}{}: unknown key{} (known here: {})",
           origin(&node, static_cast<int>(key.source().begin.line)), name,
           did_you_mean(std::string(key.str()), names), list);
    }
  }

  const toml::table* table(const toml::table& parent, const char* key,
                           const std::string& name) const {
    const toml::node* node = parent.get(key);
    if (!node) return nullptr;
    if (!node->is_table()) error(node, name, "expected a table");
    return node->as_table();
  }

  std::optional<double> number(const toml::table& t, const char* key, const std::string& name,
                               double lo, double hi, bool open_lo = false,
                               bool open_hi = false) const {
    const toml::node* node = t.get(key);
    if (!node) return std::nullopt;
    return number_of(node, name, lo, hi, open_lo, open_hi);
  }

  // A TOML number as a double. An integer that a double cannot hold exactly (past 2^53) is
  // rounded, where toml++'s value<double>() would give nothing (the fuzzer found it).
  static double as_double(const toml::node& node) {
    if (const auto* i = node.as_integer()) return static_cast<double>(i->get());
    return node.as_floating_point()->get();
  }

  double number_of(const toml::node* node, const std::string& name, double lo, double hi,
                   bool open_lo = false, bool open_hi = false) const {
    if (!node->is_number()) error(node, name, "expected a number");
    const double v = as_double(*node);
    const bool below = open_lo ? !(v > lo) : !(v >= lo);
    const bool above = open_hi ? !(v < hi) : !(v <= hi);
    if (below || above)
      error(node, name,
            fmt::format("{} is out of range {}{}, {}{}", v, open_lo ? "(" : "[", lo, hi,
                        open_hi ? ")" : "]"));
    return v;
  }

  std::optional<int64_t> integer(const toml::table& t, const char* key, const std::string& name,
                                 int64_t lo, int64_t hi) const {
    const toml::node* node = t.get(key);
    if (!node) return std::nullopt;
    if (!node->is_integer()) error(node, name, "expected an integer");
    const int64_t v = *node->value<int64_t>();
    if (v < lo || v > hi) error(node, name, fmt::format("{} is out of range [{}, {}]", v, lo, hi));
    return v;
  }

  std::optional<bool> boolean(const toml::table& t, const char* key,
                              const std::string& name) const {
    const toml::node* node = t.get(key);
    if (!node) return std::nullopt;
    if (!node->is_boolean()) error(node, name, "expected true or false");
    return *node->value<bool>();
  }

  std::optional<std::string> string(const toml::table& t, const char* key,
                                    const std::string& name) const {
    const toml::node* node = t.get(key);
    if (!node) return std::nullopt;
    if (!node->is_string()) error(node, name, "expected a string");
    return *node->value<std::string>();
  }

  // An array of exactly `count` numbers (or between min_count and count).
  std::vector<double> numbers(const toml::node* node, const std::string& name, size_t min_count,
                              size_t count) const {
    const toml::array* array = node->as_array();
    if (!array || array->size() < min_count || array->size() > count) {
      if (min_count == count)
        error(node, name, fmt::format("expected an array of {} numbers", count));
      error(node, name, fmt::format("expected an array of {} to {} numbers", min_count, count));
    }
    std::vector<double> values;
    for (size_t i = 0; i < array->size(); ++i) {
      const toml::node& item = (*array)[i];
      if (!item.is_number()) error(&item, fmt::format("{}[{}]", name, i), "expected a number");
      const double v = as_double(item);
      if (!std::isfinite(v)) error(&item, fmt::format("{}[{}]", name, i), "is not finite");
      values.push_back(v);
    }
    return values;
  }

  std::optional<Vec3f> vec3(const toml::table& t, const char* key, const std::string& name,
                            bool nonzero = false) const {
    const toml::node* node = t.get(key);
    if (!node) return std::nullopt;
    const std::vector<double> v = numbers(node, name, 3, 3);
    const Vec3f out{static_cast<float>(v[0]), static_cast<float>(v[1]), static_cast<float>(v[2])};
    if (nonzero && length(out) == 0.0f) error(node, name, "must not be the zero vector");
    return out;
  }

  // [[x, ...], ...] with each row of `width` numbers, x strictly increasing... or equal (a
  // step in the map); rows after the first in [0, 1].
  std::vector<std::vector<double>> rows(const toml::node* node, const std::string& name,
                                        size_t width, const char* layout) const {
    const toml::array* array = node->as_array();
    if (!array || array->empty())
      error(node, name, fmt::format("expected a non-empty array of {} points", layout));
    std::vector<std::vector<double>> out;
    for (size_t i = 0; i < array->size(); ++i) {
      const std::string row_name = fmt::format("{}[{}]", name, i);
      const toml::node& item = (*array)[i];
      std::vector<double> row = numbers(&item, row_name, width, width);
      for (size_t c = 1; c < width; ++c)
        if (row[c] < 0.0 || row[c] > 1.0)
          error(&item, row_name, fmt::format("value {} is out of range [0, 1]", row[c]));
      if (!out.empty() && row[0] < out.back()[0])
        error(&item, row_name,
              fmt::format("position {} is below the previous point's {}", row[0], out.back()[0]));
      out.push_back(std::move(row));
    }
    return out;
  }

  // A path in the file is relative to the file's directory; one from --set to the working
  // directory, where the command was typed.
  std::string resolve_path(const std::string& path, const toml::node* node) const {
    const fs::path p(path);
    if (p.is_absolute() || !override_of(node).empty()) return path;
    return (fs::path(base_dir_) / p).string();
  }

  const std::string& source() const { return source_; }

 private:
  std::string source_;
  std::string base_dir_;
};

void read_image(const SceneReader& r, const toml::table& root, Scene& scene) {
  const toml::table* t = r.table(root, "image", "image");
  if (!t) return;
  r.check_keys(*t, "image", {"width", "height", "size", "background"});
  if (const toml::node* size = t->get("size")) {
    if (t->get("width") || t->get("height"))
      r.error(size, "image.size", "give either size or width/height, not both");
    const std::vector<double> wh = r.numbers(size, "image.size", 2, 2);
    for (int i = 0; i < 2; ++i)
      if (wh[i] != std::floor(wh[i]) || wh[i] < 1 || wh[i] > 32768)
        r.error(size, "image.size", fmt::format("{} is not an integer in [1, 32768]", wh[i]));
    scene.width = static_cast<int>(wh[0]);
    scene.height = static_cast<int>(wh[1]);
  }
  if (auto w = r.integer(*t, "width", "image.width", 1, 32768)) scene.width = static_cast<int>(*w);
  if (auto h = r.integer(*t, "height", "image.height", 1, 32768))
    scene.height = static_cast<int>(*h);
  if (const toml::node* bg = t->get("background")) {
    const std::vector<double> c = r.numbers(bg, "image.background", 3, 4);
    for (double v : c)
      if (v < 0.0 || v > 1.0)
        r.error(bg, "image.background", fmt::format("{} is out of range [0, 1]", v));
    scene.background =
        Vec4f{static_cast<float>(c[0]), static_cast<float>(c[1]), static_cast<float>(c[2]),
              c.size() == 4 ? static_cast<float>(c[3]) : 1.0f};
  }
}

CameraKeyframe read_keyframe(const SceneReader& r, const toml::table& t, const std::string& name) {
  r.check_keys(t, name, {"time", "position", "focal_point", "up", "view_angle"});
  CameraKeyframe key;
  const auto time = r.number(t, "time", name + ".time", -1e12, 1e12);
  if (!time) r.error(&t, name, "a keyframe needs a time");
  key.time = *time;
  key.position = r.vec3(t, "position", name + ".position");
  key.focal_point = r.vec3(t, "focal_point", name + ".focal_point");
  key.up = r.vec3(t, "up", name + ".up", true);
  if (auto a = r.number(t, "view_angle", name + ".view_angle", 0.0, 180.0, true, true))
    key.view_angle = static_cast<float>(*a);
  return key;
}

void read_camera(const SceneReader& r, const toml::table& root, Scene& scene) {
  const toml::table* t = r.table(root, "camera", "camera");
  if (!t) return;
  r.check_keys(*t, "camera",
               {"position", "focal_point", "up", "view_angle", "interpolation", "frame_on",
                "keyframes", "orbit"});
  if (auto frame_on = r.string(*t, "frame_on", "camera.frame_on")) {
    if (*frame_on == "visible") {
      scene.framing = Framing::visible;
    } else if (*frame_on == "near_body") {
      scene.framing = Framing::near_body;
    } else if (*frame_on == "domain") {
      scene.framing = Framing::domain;
    } else {
      r.error(t->get("frame_on"), "camera.frame_on",
              fmt::format("\"{}\" is not one of visible, near_body, domain", *frame_on));
    }
  }
  CameraPath& cam = scene.camera;
  cam.position = r.vec3(*t, "position", "camera.position");
  cam.focal_point = r.vec3(*t, "focal_point", "camera.focal_point");
  if (auto up = r.vec3(*t, "up", "camera.up", true)) cam.up = *up;
  if (auto a = r.number(*t, "view_angle", "camera.view_angle", 0.0, 180.0, true, true))
    cam.view_angle = static_cast<float>(*a);
  if (cam.position && cam.focal_point && *cam.position == *cam.focal_point)
    r.error(t->get("focal_point"), "camera.focal_point", "equals camera.position");
  if (auto mode = r.string(*t, "interpolation", "camera.interpolation")) {
    if (*mode == "linear") {
      cam.interpolation = Interpolation::linear;
    } else if (*mode == "smooth") {
      cam.interpolation = Interpolation::smooth;
    } else {
      r.error(t->get("interpolation"), "camera.interpolation",
              fmt::format("\"{}\" is not one of linear, smooth", *mode));
    }
  }
  if (const toml::node* keys = t->get("keyframes")) {
    const toml::array* array = keys->as_array();
    if (!array || array->empty() || !array->is_array_of_tables())
      r.error(keys, "camera.keyframes", "expected [[camera.keyframes]] tables");
    for (size_t i = 0; i < array->size(); ++i) {
      const std::string name = fmt::format("camera.keyframes[{}]", i);
      CameraKeyframe key = read_keyframe(r, *(*array)[i].as_table(), name);
      if (!cam.keyframes.empty() && !(key.time > cam.keyframes.back().time))
        r.error(&(*array)[i], name + ".time",
                fmt::format("{} does not follow the previous keyframe's time {}", key.time,
                            cam.keyframes.back().time));
      cam.keyframes.push_back(key);
    }
  }
  if (const toml::table* orbit = r.table(*t, "orbit", "camera.orbit")) {
    if (!cam.keyframes.empty())
      r.error(orbit, "camera.orbit", "a camera has keyframes or an orbit, not both");
    r.check_keys(*orbit, "camera.orbit", {"center", "axis", "period", "start_angle"});
    CameraOrbit o;
    o.center = r.vec3(*orbit, "center", "camera.orbit.center");
    o.axis = r.vec3(*orbit, "axis", "camera.orbit.axis", true);
    if (auto period = r.number(*orbit, "period", "camera.orbit.period", -1e9, 1e9)) {
      if (*period == 0.0) r.error(orbit->get("period"), "camera.orbit.period", "must not be 0");
      o.period = *period;
    }
    if (auto a = r.number(*orbit, "start_angle", "camera.orbit.start_angle", -360.0, 360.0))
      o.start_angle = *a;
    cam.orbit = o;
  }
}

void read_transfer_function(const SceneReader& r, const toml::table& root, Scene& scene) {
  const toml::table* t = r.table(root, "transfer_function", "transfer_function");
  if (!t) return;
  const std::string p = "transfer_function";
  r.check_keys(*t, p,
               {"colormap", "colormap_name", "colors", "color_space", "opacity", "range", "units",
                "unit_distance", "table_entries"});
  TransferFunction& tf = scene.transfer_function;
  if (auto units = r.string(*t, "units", p + ".units")) {
    if (*units == "data") {
      tf.data_units = true;
    } else if (*units != "normalized") {
      r.error(t->get("units"), p + ".units",
              fmt::format("\"{}\" is not one of normalized, data", *units));
    }
  }
  const toml::node* colormap = t->get("colormap");
  const toml::node* colors = t->get("colors");
  if (colormap && colors) r.error(colors, p + ".colors", "give colormap or colors, not both");
  const toml::node* colormap_name = t->get("colormap_name");
  if (colormap_name && colors)
    r.error(colors, p + ".colors", "give colormap_name or colors, not both");
  if (colormap || colormap_name) {
    const std::string name = r.string(*t, "colormap_name", p + ".colormap_name").value_or("");
    const std::string name_where =
        colormap_name
            ? r.origin(colormap_name, static_cast<int>(colormap_name->source().begin.line)) + p +
                  ".colormap_name"
            : std::string();
    ColorMap map;
    if (colormap) {
      const auto file = r.string(*t, "colormap", p + ".colormap");
      tf.colormap_file = fs::absolute(r.resolve_path(*file, colormap)).lexically_normal().string();
      try {
        map = load_paraview_colormap(tf.colormap_file, name);
      } catch (const Error&) {
        // A name from --set that the scene's file lacks but hv ships
        // (--set transfer_function.colormap_name=Viridis over the demo's scene) is the preset.
        const std::optional<ColorMap> preset = SceneReader::override_of(colormap_name).empty()
                                                   ? std::nullopt
                                                   : find_colormap_preset(name);
        if (name.empty() || !preset) throw;
        map = *preset;
        tf.colormap_file.clear();
      }
    } else {
      // A name alone is one of the presets hv ships (render/colormap_presets.h).
      map = colormap_preset(name, name_where);
    }
    tf.colormap_name = map.name;
    // A preset's positions are rescaled onto the range, as ParaView applies one; in data
    // units they are taken as written.
    tf.colors = tf.data_units ? map : normalized_colormap(map);
    tf.opacity.clear();  // the preset's own opacity points, unless the scene gives some
    tf.default_opacity = false;
  }
  if (colors) {
    tf.colormap_name.clear();
    tf.colors = ColorMap{};
    tf.colors.name = "inline";
    tf.colors.space = ColorSpace::rgb;
    for (const auto& row : r.rows(colors, p + ".colors", 4, "[x, r, g, b]"))
      tf.colors.colors.push_back(ColorPoint{
          static_cast<float>(row[0]),
          {static_cast<float>(row[1]), static_cast<float>(row[2]), static_cast<float>(row[3])}});
  }
  if (auto space = r.string(*t, "color_space", p + ".color_space"))
    tf.colors.space =
        parse_color_space(*space, fmt::format("{}:{}: {}.color_space", r.source(),
                                              t->get("color_space")->source().begin.line, p));
  if (const toml::node* opacity = t->get("opacity")) {
    tf.default_opacity = false;
    tf.opacity.clear();
    for (const auto& row : r.rows(opacity, p + ".opacity", 2, "[x, opacity]"))
      tf.opacity.push_back(OpacityPoint{static_cast<float>(row[0]), static_cast<float>(row[1])});
  } else if ((colormap || colormap_name) && tf.colors.opacities.empty()) {
    tf.opacity = TransferFunction::cool_to_warm().opacity;  // the default's ramp
    tf.default_opacity = true;
  }
  if (const toml::node* range = t->get("range")) {
    const std::vector<double> lohi = r.numbers(range, p + ".range", 2, 2);
    if (!(lohi[1] > lohi[0]))
      r.error(
          range, p + ".range",
          fmt::format("[{}, {}] is empty: the first must be below the second", lohi[0], lohi[1]));
    tf.range = ScalarRange{static_cast<float>(lohi[0]), static_cast<float>(lohi[1])};
  }
  if (auto d = r.number(*t, "unit_distance", p + ".unit_distance", 0.0, 1e30, true))
    tf.unit_distance = static_cast<float>(*d);
  if (auto n = r.integer(*t, "table_entries", p + ".table_entries", 2, 65536))
    tf.table_entries = static_cast<int>(*n);
}

void read_lighting(const SceneReader& r, const toml::table& root, Scene& scene) {
  const toml::table* t = r.table(root, "lighting", "lighting");
  if (!t) return;
  r.check_keys(*t, "lighting",
               {"enabled", "direction", "ambient", "diffuse", "specular", "shininess"});
  Lighting& l = scene.lighting;
  if (auto e = r.boolean(*t, "enabled", "lighting.enabled")) l.enabled = *e;
  if (const toml::node* dir = t->get("direction")) {
    if (dir->is_string()) {
      if (*dir->value<std::string>() != "headlight")
        r.error(dir, "lighting.direction", "expected [x, y, z] or \"headlight\"");
      l.direction = Vec3f{0, 0, 0};
    } else {
      l.direction = normalize(*r.vec3(*t, "direction", "lighting.direction", true));
    }
  }
  if (auto v = r.number(*t, "ambient", "lighting.ambient", 0.0, 10.0)) l.ambient = float(*v);
  if (auto v = r.number(*t, "diffuse", "lighting.diffuse", 0.0, 10.0)) l.diffuse = float(*v);
  if (auto v = r.number(*t, "specular", "lighting.specular", 0.0, 10.0)) l.specular = float(*v);
  if (auto v = r.number(*t, "shininess", "lighting.shininess", 1.0, 10000.0))
    l.shininess = float(*v);
}

void read_sampling(const SceneReader& r, const toml::table& root, Scene& scene) {
  const toml::table* t = r.table(root, "sampling", "sampling");
  if (!t) return;
  const std::string p = "sampling";
  r.check_keys(*t, p,
               {"method", "fine_samples_per_voxel", "coarse_samples_per_voxel", "preintegration",
                "preintegration_table_size", "step_table_size", "tf_tolerance", "reference_step"});
  if (auto m = r.string(*t, "method", p + ".method"))
    scene.method = parse_method(
        *m, fmt::format("{}:{}: {}.method", r.source(), t->get("method")->source().begin.line, p));
  if (auto v =
          r.number(*t, "fine_samples_per_voxel", p + ".fine_samples_per_voxel", 0.0, 1000.0, true))
    scene.fine_samples_per_voxel = float(*v);
  if (auto v = r.number(*t, "coarse_samples_per_voxel", p + ".coarse_samples_per_voxel", 0.0,
                        1000.0, true))
    scene.coarse_samples_per_voxel = float(*v);
  if (auto b = r.boolean(*t, "preintegration", p + ".preintegration")) scene.preintegration = *b;
  if (auto n =
          r.integer(*t, "preintegration_table_size", p + ".preintegration_table_size", 16, 4096))
    scene.preintegration_table_size = static_cast<int>(*n);
  if (auto n = r.integer(*t, "step_table_size", p + ".step_table_size", 0, 4096)) {
    if (*n == 1) {
      r.error(t->get("step_table_size"), p + ".step_table_size",
              "1 is neither 0 (off) nor 2 or more");
    }
    scene.step_table_size = static_cast<int>(*n);
  }
  if (auto v = r.number(*t, "tf_tolerance", p + ".tf_tolerance", 0.0, 0.1))
    scene.tf_tolerance = float(*v);
  if (auto v = r.number(*t, "reference_step", p + ".reference_step", 0.0, 1e30))
    scene.reference_step = float(*v);
}

void read_animation(const SceneReader& r, const toml::table& root, Scene& scene) {
  const toml::table* t = r.table(root, "animation", "animation");
  if (!t) return;
  r.check_keys(*t, "animation", {"frame_rate", "frames", "step_mode"});
  if (auto v = r.number(*t, "frame_rate", "animation.frame_rate", 0.0, 1000.0, true))
    scene.frame_rate = *v;
  if (auto n = r.integer(*t, "frames", "animation.frames", 0, 10000000)) scene.frame_count = *n;
  if (auto mode = r.string(*t, "step_mode", "animation.step_mode")) {
    if (*mode == "wrap") {
      scene.step_mode = StepMode::wrap;
    } else if (*mode == "clamp") {
      scene.step_mode = StepMode::clamp;
    } else {
      r.error(t->get("step_mode"), "animation.step_mode",
              fmt::format("\"{}\" is not one of wrap, clamp", *mode));
    }
  }
}

void read_annotations(const SceneReader& r, const toml::table& root, Scene& scene) {
  const toml::table* t = r.table(root, "annotations", "annotations");
  if (!t) return;
  const std::string p = "annotations";
  r.check_keys(
      *t, p, {"color_bar", "color_bar_title", "title", "label", "font_size", "text_color", "font"});
  Annotations& a = scene.annotations;
  if (auto b = r.boolean(*t, "color_bar", p + ".color_bar")) a.color_bar = *b;
  if (auto s = r.string(*t, "color_bar_title", p + ".color_bar_title")) a.color_bar_title = *s;
  if (auto s = r.string(*t, "title", p + ".title")) a.title = *s;
  if (auto s = r.string(*t, "label", p + ".label")) {
    const toml::node* node = t->get("label");
    // Formatted once here, so that a bad template is a scene error, not a failed frame.
    format_frame_label(*s, 0.0, 0, 0, "",
                       r.origin(node, static_cast<int>(node->source().begin.line)) + p + ".label");
    a.label = *s;
  }
  if (auto n = r.integer(*t, "font_size", p + ".font_size", 0, 1000)) a.font_size = int(*n);
  if (auto c = r.vec3(*t, "text_color", p + ".text_color")) {
    for (int i = 0; i < 3; ++i)
      if ((*c)[i] < 0.0f || (*c)[i] > 1.0f)
        r.error(t->get("text_color"), p + ".text_color",
                fmt::format("{} is out of range [0, 1]", (*c)[i]));
    a.text_color = *c;
  }
  if (auto s = r.string(*t, "font", p + ".font")) {
    if (s->empty()) r.error(t->get("font"), p + ".font", "must not be empty");
    const toml::node* node = t->get("font");
    // A path (it names a directory or an extension) is resolved like a colour map file.
    const bool is_path = s->find('/') != std::string::npos || fs::path(*s).has_extension();
    a.font = is_path ? r.resolve_path(*s, node) : *s;
  }
}

}  // namespace

const char* framing_name(Framing framing) {
  switch (framing) {
    case Framing::visible:
      return "visible";
    case Framing::near_body:
      return "near_body";
    case Framing::domain:
      return "domain";
  }
  return "?";
}

int Annotations::font_size_for(int height) const {
  if (font_size > 0) return font_size;
  return std::clamp(height / 30, 10, 48);
}

namespace {

// A format spec fmt accepts for the kind of value: [[fill]align][sign][#][0][width][.precision]
// [type]. Checked here, before fmt sees it: an invalid template is the user's error, and an
// exception thrown inside fmt's formatting does not unwind cleanly in every build.
bool valid_label_spec(const std::string& spec, char kind) {
  static const std::regex number(R"(^([^{}]?[<>^])?[+ -]?#?0?[0-9]{0,3}(\.[0-9]{1,2})?[eEfFgG]?$)");
  static const std::regex integer(R"(^([^{}]?[<>^])?[+ -]?#?0?[0-9]{0,3}[dxXbo]?$)");
  static const std::regex text(R"(^([^{}]?[<>^])?[0-9]{0,3}s?$)");
  return std::regex_match(spec, kind == 'f' ? number : kind == 'i' ? integer : text);
}

}  // namespace

std::string format_frame_label(const std::string& label, double time, int64_t step, int64_t frame,
                               const std::string& field, const std::string& where) {
  auto refuse = [&](const std::string& why) {
    fail(ExitCode::usage,
         "{}: \"{}\" is not a label template ({}); it may use {{time}}, {{step}}, {{frame}}, "
         "{{field}}, e.g. \"t = {{time:.3f}} s\"",
         where, label, why);
  };
  std::string out;
  for (size_t i = 0; i < label.size(); ++i) {
    const char c = label[i];
    if (c == '}') {
      if (i + 1 < label.size() && label[i + 1] == '}') {
        out += '}';
        ++i;
        continue;
      }
      refuse("a '}' without its '{'");
    }
    if (c != '{') {
      out += c;
      continue;
    }
    if (i + 1 < label.size() && label[i + 1] == '{') {
      out += '{';
      ++i;
      continue;
    }
    const size_t close = label.find('}', i);
    if (close == std::string::npos) refuse("a '{' without its '}'");
    const std::string inside = label.substr(i + 1, close - i - 1);
    const size_t colon = inside.find(':');
    const std::string name = inside.substr(0, colon);
    const std::string spec = colon == std::string::npos ? "" : inside.substr(colon + 1);
    const char kind = name == "time"                        ? 'f'
                      : (name == "step" || name == "frame") ? 'i'
                      : name == "field"                     ? 's'
                                                            : '?';
    if (kind == '?') refuse("no field named \"" + name + "\"");
    if (!valid_label_spec(spec, kind)) refuse("\"" + spec + "\" is not a format for " + name);
    const std::string format = "{:" + spec + "}";
    if (kind == 'f')
      out += fmt::format(fmt::runtime(format), time);
    else if (kind == 'i')
      out += fmt::format(fmt::runtime(format), name == "step" ? step : frame);
    else
      out += fmt::format(fmt::runtime(format), field);
    i = close;
  }
  return out;
}

const char* step_mode_name(StepMode mode) {
  return mode == StepMode::wrap ? "wrap" : "clamp";
}

Scene parse_scene(const std::string& text, const std::string& source, const std::string& base_dir,
                  const std::vector<std::string>& overrides) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    fail(ExitCode::usage, "{}:{}: {}", source, e.source().begin.line, e.description());
  }
  apply_scene_overrides(root, overrides);
  SceneReader r(source, base_dir);
  r.check_keys(root, "",
               {"field", "image", "camera", "transfer_function", "lighting", "sampling",
                "animation", "annotations"});
  Scene scene;
  scene.source = source;
  if (auto field = r.string(root, "field", "field")) {
    if (field->empty()) r.error(root.get("field"), "field", "must not be empty");
    scene.field = *field;
  }
  read_image(r, root, scene);
  read_camera(r, root, scene);
  read_transfer_function(r, root, scene);
  read_lighting(r, root, scene);
  read_sampling(r, root, scene);
  read_animation(r, root, scene);
  read_annotations(r, root, scene);
  return scene;
}

Scene load_scene(const std::string& path, const std::vector<std::string>& overrides) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(ExitCode::usage, "{}: cannot open scene file", path);
  std::ostringstream text;
  text << in.rdbuf();
  const fs::path parent = fs::path(path).parent_path();
  return parse_scene(text.str(), path, parent.empty() ? "." : parent.string(), overrides);
}

float Scene::unit_distance(const Box3f& domain) const {
  if (transfer_function.unit_distance > 0.0f) return transfer_function.unit_distance;
  const float diagonal = domain.empty() ? 1.0f : length(domain.size());
  return diagonal > 0.0f ? 0.01f * diagonal : 1.0f;
}

CameraView Scene::camera_view(int64_t frame, const Box3f& framing_box) const {
  return make_view(camera.pose_at(frame_time(frame), framing_box), width, height);
}

RenderSettings Scene::render_settings(ScalarRange data_range, const Box3f& domain) const {
  RenderSettings s;
  s.method = method;
  const ScalarRange range = resolve_range(transfer_function, data_range);
  s.transfer_function = sample_transfer_function(transfer_function, range, unit_distance(domain));
  s.tf_min = range.lo;
  s.tf_max = range.hi;
  s.lighting = lighting;
  s.fine_samples_per_voxel = fine_samples_per_voxel;
  s.coarse_samples_per_voxel = coarse_samples_per_voxel;
  s.preintegration = preintegration;
  s.preintegration_table_size = preintegration_table_size;
  s.step_table_size = step_table_size;
  s.tf_tolerance = tf_tolerance;
  s.reference_step = reference_step;
  // The scene names a straight colour; the renderer composites over a premultiplied one.
  s.background = Vec4f{background.x * background.w, background.y * background.w,
                       background.z * background.w, background.w};
  return s;
}

}  // namespace hv
