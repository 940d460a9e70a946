// Frames know how they were made. Each frame file carries its recipe, everything that decides
// its pixels, as JSON (hv:recipe: the tool's version, the renderer, the store's and the step's
// identity, the step, the field, the image size and background, the frame's camera, the resolved
// transfer function, lighting, sampling and annotations) and the recipe's digest (hv:digest, 16
// hex digits of xxhash64), in the EXR header and the PNG's text chunks. A rerun keeps a frame
// only when the digest it would write equals the one in its files, and names what changed
// otherwise. What does not change pixels stays out (the scene file's name, the frame count, the
// output kinds), so a longer movie or another --frames range keeps the frames it shares.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "kernels/camera.h"
#include "render/scene.h"
#include "render/transfer_function.h"

namespace hv {

inline constexpr const char* kDigestKey = "hv:digest";
inline constexpr const char* kRecipeKey = "hv:recipe";

// What besides the scene decides a frame's pixels.
struct FrameSources {
  std::string store;      // the store's identity (settings fingerprint, base chunk checksum)
  std::string step_data;  // the step's chunk checksum
  std::string renderer;   // "cpu", or the GPU backend with its options
};

struct FrameRecipeInputs {
  const Scene* scene = nullptr;
  CameraView camera;
  ScalarRange range;           // the transfer function's resolved range
  float unit_distance = 0.0f;  // resolved
  std::string field;
  int64_t step = -1;
  std::string label;  // the frame's label text, already formatted (annotations)
  FrameSources sources;
};

nlohmann::json frame_recipe(const FrameRecipeInputs& inputs);

// 16 lower-case hex digits of xxhash64 over the recipe's compact JSON.
std::string recipe_digest(const nlohmann::json& recipe);

// The parts in which two recipes differ, as dotted keys ("image.size", "camera",
// "transfer_function.range", "hv" for the tool's version); empty when equal.
std::vector<std::string> recipe_differences(const nlohmann::json& before,
                                            const nlohmann::json& now);

}  // namespace hv
