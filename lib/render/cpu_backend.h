// The CPU backend: the per-pixel kernels of kernels/ over 16x16 image tiles on the TBB pool.
#pragma once

#include "kernels/render_params.h"
#include "render/renderer.h"

namespace hv {

constexpr int kTileSize = 16;

// Fills image.rgba, image.depth and the counters of image.stats (width and height from the
// camera). `method` picks the entry point once per pixel, outside the ray loops.
void render_cpu(const RenderParams& params, Method method, FrameImage& image);

}  // namespace hv
