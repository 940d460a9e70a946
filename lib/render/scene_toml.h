// A scene written back as TOML with every key, the automatic values resolved (field, camera
// pose, range, unit distance): what hv-render --dry-run prints, and a scene file that renders
// the same frames when given back (the printed camera replaces the automatic framing).
#pragma once

#include <string>

#include "render/camera_path.h"
#include "render/scene.h"

namespace hv {

struct ResolvedScene {
  std::string field;
  CameraPose base_pose;  // the camera's base pose after framing
  ScalarRange range;
  float unit_distance = 0.0f;
};

std::string scene_to_toml(const Scene& scene, const ResolvedScene& resolved);

}  // namespace hv
