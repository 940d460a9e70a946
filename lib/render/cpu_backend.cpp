#include "render/cpu_backend.h"

#include <algorithm>
#include <atomic>

#include "core/parallel.h"
#include "kernels/multi_pass.h"
#include "kernels/reference.h"
#include "kernels/single_pass.h"

namespace hv {

void render_cpu(const RenderParams& params, Method method, FrameImage& image) {
  const int width = params.camera.width, height = params.camera.height;
  image.width = width;
  image.height = height;
  image.rgba.assign(static_cast<size_t>(width) * height, Vec4f{});
  image.depth.assign(static_cast<size_t>(width) * height, 0.0f);
  const int tiles_x = (width + kTileSize - 1) / kTileSize;
  const int tiles_y = (height + kTileSize - 1) / kTileSize;
  std::atomic<uint64_t> nan_samples{0}, steps{0}, bound_hits{0};
  std::atomic<int32_t> max_layers{0};
  parallel_for(0, int64_t(tiles_x) * tiles_y, [&](int64_t tile) {
    const int x0 = static_cast<int>(tile % tiles_x) * kTileSize;
    const int y0 = static_cast<int>(tile / tiles_x) * kTileSize;
    uint64_t tile_nan = 0, tile_steps = 0, tile_bounds = 0;
    int32_t tile_layers = 0;
    for (int py = y0; py < std::min(y0 + kTileSize, height); ++py) {
      for (int px = x0; px < std::min(x0 + kTileSize, width); ++px) {
        const size_t index = static_cast<size_t>(py) * width + px;
        PixelStats stats;
        switch (method) {
          case Method::single_pass:
            single_pass_pixel(params, px, py, image.rgba[index], image.depth[index], stats);
            break;
          case Method::multi_pass:
            multi_pass_pixel(params, px, py, image.rgba[index], image.depth[index], stats);
            break;
          case Method::reference:
            reference_pixel(params, px, py, image.rgba[index], image.depth[index], stats);
            break;
        }
        tile_nan += stats.nan_samples;
        tile_steps += stats.steps;
        tile_bounds += stats.bound_hits;
        tile_layers = std::max(tile_layers, static_cast<int32_t>(stats.layers));
      }
    }
    nan_samples += tile_nan;
    steps += tile_steps;
    bound_hits += tile_bounds;
    int32_t seen = max_layers.load();
    while (tile_layers > seen && !max_layers.compare_exchange_weak(seen, tile_layers)) {
    }
  });
  image.stats.nan_samples = nan_samples.load();
  image.stats.steps = steps.load();
  image.stats.bound_hits = bound_hits.load();
  image.stats.max_layers = max_layers.load();
  image.stats.rays = static_cast<uint64_t>(width) * height;
}

}  // namespace hv
