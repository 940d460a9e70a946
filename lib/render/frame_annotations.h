// The scene's annotations (Scene::annotations) drawn into a frame's PNG bytes: the colour bar of
// the transfer function's colours over its range with round tick values and the field's name,
// the title at the top, the frame's label (time, step) at the bottom left. Layout scales with
// the image; the EXR is never annotated.
#pragma once

#include <string>

#include "image/annotate.h"
#include "render/scene.h"

namespace hv {

void draw_frame_annotations(Rgba8View image, const Scene& scene, ScalarRange range,
                            const std::string& field, const std::string& label);

// The colour bar's colours: the transfer function's display colours at `count` values evenly
// over `range`, from the low end up.
std::vector<std::array<uint8_t, 3>> color_bar_colors(const TransferFunction& tf, ScalarRange range,
                                                     int count = 256);

}  // namespace hv
