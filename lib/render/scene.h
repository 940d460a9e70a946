// Scene files (TOML): what a movie shows and how, naming only what differs from the defaults
// (DESIGN.md decision 10). The keys, their defaults and their ranges are in docs/scene.md;
// configs/ has examples. Parsing is strict: an unknown key, a value of the wrong type or out of
// range is an hv::Error(usage) naming the file, the line and the dotted key.
//
// A scene maps to the renderer's RenderSettings (once per step, because the automatic range
// and unit distance come from the data) and to one CameraView per output frame (from the
// frame's movie time, independent of the data's steps).
#pragma once

#include <cstdint>
#include <string>

#include "render/camera_path.h"
#include "render/renderer.h"
#include "render/transfer_function.h"

namespace hv {

// Which step an output frame shows once the frames outnumber the steps.
enum class StepMode {
  wrap,   // frame i shows step list[i mod n] (a looping movie)
  clamp,  // frame i shows step list[min(i, n - 1)] (the camera moves on over the last step)
};

struct Scene {
  std::string source = "<defaults>";  // the file it came from, for messages
  std::string field;                  // empty: the store's first variable

  int width = 512, height = 512;
  Vec4f background{0.0f, 0.0f, 0.0f, 0.0f};  // straight linear RGBA

  CameraPath camera;
  TransferFunction transfer_function = TransferFunction::cool_to_warm();
  Lighting lighting;

  Method method = Method::multi_pass;
  float fine_samples_per_voxel = 2.0f, coarse_samples_per_voxel = 10.0f;
  bool preintegration = true;
  int preintegration_table_size = 1024;
  float reference_step = 0.0f;

  double frame_rate = 24.0;  // output frames per movie second (camera time = frame / rate)
  int64_t frame_count = 0;   // 0: one frame per step shown
  StepMode step_mode = StepMode::wrap;

  double frame_time(int64_t frame) const { return static_cast<double>(frame) / frame_rate; }
  CameraView camera_view(int64_t frame, const Box3f& domain) const;
  // The renderer's settings for a step whose field spans `data_range` inside `domain`.
  RenderSettings render_settings(ScalarRange data_range, const Box3f& domain) const;
  // The unit distance the opacity refers to (the scene's, or a hundredth of the diagonal).
  float unit_distance(const Box3f& domain) const;
};

// Reads and validates a scene file; relative paths inside it (a colour map) are relative to
// the file's directory.
Scene load_scene(const std::string& path);
// The same from text; `source` names it in messages, `base_dir` resolves relative paths.
Scene parse_scene(const std::string& text, const std::string& source,
                  const std::string& base_dir = ".");

const char* step_mode_name(StepMode mode);

}  // namespace hv
