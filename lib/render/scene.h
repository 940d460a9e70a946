// Scene files (TOML): what a movie shows and how, naming only what differs from the defaults
// (DESIGN.md decision 10). The keys, their defaults and their ranges are in docs/scene.md;
// configs/ has examples. Parsing is strict: an unknown key, a value of the wrong type or out of
// range is an hv::Error(usage) naming the file, the line and the dotted key. Command-line
// overrides (hv-render --set KEY=VALUE, render/scene_overrides.h) go into the same tree before
// it is read, so they are validated alike and their messages name the --set.
//
// A scene maps to the renderer's RenderSettings (once per step, because the automatic range
// and unit distance come from the data) and to one CameraView per output frame (from the
// frame's movie time, independent of the data's steps).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "render/camera_path.h"
#include "render/renderer.h"
#include "render/transfer_function.h"

namespace hv {

// Which step an output frame shows once the frames outnumber the steps.
enum class StepMode {
  wrap,   // frame i shows step list[i mod n] (a looping movie)
  clamp,  // frame i shows step list[min(i, n - 1)] (the camera moves on over the last step)
};

// What the automatic camera (no camera.position) frames: the box whose bounding sphere fills
// the view, and whose centre is the focal point when camera.focal_point is unset.
enum class Framing {
  visible,    // what the transfer function shows at the movie's first step (else near_body)
  near_body,  // the near-body blocks at the movie's first step
  domain,     // the whole domain (the off-body grid's box)
};
const char* framing_name(Framing framing);

// Overlays drawn into the PNG frames (never into the EXR, which stays the clean linear image;
// its hv:recipe attribute records them). Nothing is drawn unless a scene asks.
struct Annotations {
  bool color_bar = false;
  std::string color_bar_title;  // empty: the field's name
  std::string title;            // at the top centre; empty: none
  // At the bottom left; a template with {time}, {step}, {frame} and {field} in fmt's syntax
  // ("t = {time:.3f} s  step {step}"); empty: none.
  std::string label;
  int font_size = 0;                   // pixels; 0: from the image height
  Vec3f text_color{1.0f, 1.0f, 1.0f};  // display (sRGB) colour
  std::string font = "DejaVuSans";     // a font name OpenImageIO finds, or a font file

  bool any() const { return color_bar || !title.empty() || !label.empty(); }
  // The font size in pixels for an image `height` high.
  int font_size_for(int height) const;
};

// The label of one frame: the template with its fields filled in. Throws hv::Error(usage)
// naming `where` for a template fmt cannot format.
std::string format_frame_label(const std::string& label, double time, int64_t step, int64_t frame,
                               const std::string& field,
                               const std::string& where = "annotations.label");

struct Scene {
  std::string source = "<defaults>";  // the file it came from, for messages
  std::string field;                  // empty: the store's first variable

  int width = 512, height = 512;
  Vec4f background{0.0f, 0.0f, 0.0f, 0.0f};  // straight linear RGBA

  CameraPath camera;
  Framing framing = Framing::visible;
  TransferFunction transfer_function = TransferFunction::cool_to_warm();
  Lighting lighting;

  Method method = Method::multi_pass;
  float fine_samples_per_voxel = 2.0f, coarse_samples_per_voxel = 10.0f;
  bool preintegration = true;
  int preintegration_table_size = 1024;
  int step_table_size = kDefaultStepTableSize;  // 0: off (RenderSettings::step_table_size)
  float tf_tolerance = kDefaultTfTolerance;     // RenderSettings::tf_tolerance
  float reference_step = 0.0f;

  double frame_rate = 24.0;  // output frames per movie second (camera time = frame / rate)
  int64_t frame_count = 0;   // 0: one frame per step shown
  StepMode step_mode = StepMode::wrap;

  Annotations annotations;

  double frame_time(int64_t frame) const { return static_cast<double>(frame) / frame_rate; }
  // The camera of output frame `frame`; unset position and focal point are framed on
  // `framing_box` (the domain, or what Scene::framing chose).
  CameraView camera_view(int64_t frame, const Box3f& framing_box) const;
  // The renderer's settings for a step whose field spans `data_range` inside `domain`.
  RenderSettings render_settings(ScalarRange data_range, const Box3f& domain) const;
  // The unit distance the opacity refers to (the scene's, or a hundredth of the diagonal).
  float unit_distance(const Box3f& domain) const;
};

// Reads and validates a scene file; relative paths inside it (a colour map) are relative to
// the file's directory, those in `overrides` (--set KEY=VALUE) to the working directory.
Scene load_scene(const std::string& path, const std::vector<std::string>& overrides = {});
// The same from text; `source` names it in messages, `base_dir` resolves relative paths.
Scene parse_scene(const std::string& text, const std::string& source,
                  const std::string& base_dir = ".",
                  const std::vector<std::string>& overrides = {});

const char* step_mode_name(StepMode mode);

}  // namespace hv
