// The CPU backend: the kernels/ pixel passes over 16x16 image tiles on the TBB pool, through the
// frame driver (frame_driver.h) like the CUDA backend.
#pragma once

namespace hv {

constexpr int kTileSize = 16;

}  // namespace hv
