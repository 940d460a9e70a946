// Before a run renders anything: each output frame of the range, its step, camera and recipe
// (render/frame_digest.h), and whether its files can be kept. A frame is kept when every file
// it writes exists and carries the digest this run would write; otherwise it is rendered, and
// the plan says why: missing, --force, made with other settings (and which), made by an hv
// that wrote no digest, or unreadable. hv-render --dry-run prints the plan without rendering.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "render/frame_loop.h"

namespace hv {

enum class FrameDecision {
  keep,        // every file there with this run's digest
  missing,     // a file is not there
  forced,      // --force
  changed,     // made with other settings (FramePlan::changed says which)
  unmarked,    // no digest in a file (made before frames carried one, or by another tool)
  unreadable,  // a file cannot be read as an image
};
const char* frame_decision_name(FrameDecision decision);

// The files one frame writes.
struct FrameFiles {
  std::string exr;  // empty: none
  std::string png;  // empty: none
  std::vector<std::string> list() const;
};
FrameFiles frame_files(const FrameLoopOptions& options, int64_t frame);

struct FramePlan {
  int64_t frame = 0;
  int64_t step = -1;
  double time = 0.0;
  FrameFiles files;
  CameraView camera;
  std::string label;  // the annotation label's text for this frame (empty: none)
  nlohmann::json recipe;
  std::string digest;
  FrameDecision decision = FrameDecision::missing;
  std::vector<std::string> changed;  // FrameDecision::changed: the parts that differ
  std::string note;                  // FrameDecision::unreadable: why
};

struct RunPlan {
  ScalarRange range;              // the transfer function's, held for the whole movie
  RenderSettings settings;        // the renderer's, for every frame
  Box3f framing;                  // the box the automatic camera frames
  std::vector<FramePlan> frames;  // the frames of the range, in order
};

// Needs the range known up front: the scene's, or options.data_range.
RunPlan plan_frames(const Scene& scene, const FrameLoopOptions& options);

// "24 frames (0-23): 20 kept, 4 to render: 2 missing, 2 made with other settings (image.size)".
std::string describe_plan(const std::vector<FramePlan>& frames);

}  // namespace hv
