#include "render/cpu_backend.h"

#include <algorithm>
#include <atomic>
#include <vector>

#include <spdlog/spdlog.h>

#include "core/parallel.h"
#include "render/backend.h"
#include "render/frame_driver.h"

namespace hv {
namespace {

// The CPU launcher of the frame driver: every pass over 16x16 tiles on the pool; counters are
// summed per tile, then once per tile into the frame's.
class CpuLaunch {
 public:
  static constexpr bool kTextures = false;

  CpuLaunch(int width, int height, FrameImage& image)
      : width_(width), height_(height), image_(image) {
    const size_t pixels = static_cast<size_t>(width) * height;
    image.width = width;
    image.height = height;
    image.rgba.assign(pixels, Vec4f{});
    image.depth.assign(pixels, 0.0f);
  }

  PixelOutput output() { return {image_.rgba.data(), image_.depth.data()}; }
  MultiPassRay* rays() {
    rays_.resize(static_cast<size_t>(width_) * height_);
    return rays_.data();
  }

  template <typename F>
  void each(const F& f) {
    tiles([&](int px, int py, int64_t i, PixelStats&) { f(px, py, i); });
  }
  template <typename F>
  void each_counted(const F& f) {
    tiles(f);
  }
  template <typename F>
  uint64_t count(const F& f) {
    std::atomic<uint64_t> total{0};
    parallel_for(0, tile_count(), [&](int64_t tile) {
      uint64_t n = 0;
      for_tile(tile, [&](int px, int py, int64_t i) { n += f(px, py, i) ? 1 : 0; });
      total += n;
    });
    return total.load();
  }
  void add_bound_hits(uint64_t n) {  // n rays stopped by the peel bound
    bound_hits_ += n;
    bound_rays_ += n;
  }
  void add_pass() {}

  void finish() {
    image_.stats.nan_samples = nan_samples_.load();
    image_.stats.steps = steps_.load();
    image_.stats.bound_hits = bound_hits_.load();
    image_.stats.bound_rays = bound_rays_.load();
    image_.stats.max_layers = max_layers_.load();
    image_.stats.rays = static_cast<uint64_t>(width_) * height_;
  }

 private:
  int64_t tile_count() const {
    const int tiles_x = (width_ + kTileSize - 1) / kTileSize;
    const int tiles_y = (height_ + kTileSize - 1) / kTileSize;
    return int64_t(tiles_x) * tiles_y;
  }
  template <typename F>
  void for_tile(int64_t tile, const F& f) const {
    const int tiles_x = (width_ + kTileSize - 1) / kTileSize;
    const int x0 = static_cast<int>(tile % tiles_x) * kTileSize;
    const int y0 = static_cast<int>(tile / tiles_x) * kTileSize;
    for (int py = y0; py < std::min(y0 + kTileSize, height_); ++py)
      for (int px = x0; px < std::min(x0 + kTileSize, width_); ++px)
        f(px, py, static_cast<int64_t>(py) * width_ + px);
  }
  template <typename F>
  void tiles(const F& f) {
    parallel_for(0, tile_count(), [&](int64_t tile) {
      uint64_t tile_nan = 0, tile_steps = 0, tile_bounds = 0, tile_bound_rays = 0;
      int32_t tile_layers = 0;
      for_tile(tile, [&](int px, int py, int64_t i) {
        PixelStats stats;
        f(px, py, i, stats);
        tile_nan += stats.nan_samples;
        tile_steps += stats.steps;
        tile_bounds += stats.bound_hits;
        tile_bound_rays += stats.bound_hits > 0 ? 1 : 0;
        // Which rays, for whoever looks into one (-v): the frame's warning gives the count.
        if (stats.bound_hits > 0)
          spdlog::debug("pixel ({}, {}): {} walk(s) stopped at a walk bound", px, py,
                        stats.bound_hits);
        tile_layers = std::max(tile_layers, static_cast<int32_t>(stats.layers));
      });
      nan_samples_ += tile_nan;
      steps_ += tile_steps;
      bound_hits_ += tile_bounds;
      bound_rays_ += tile_bound_rays;
      int32_t seen = max_layers_.load();
      while (tile_layers > seen && !max_layers_.compare_exchange_weak(seen, tile_layers)) {
      }
    });
  }

  int width_, height_;
  FrameImage& image_;
  std::vector<MultiPassRay> rays_;
  std::atomic<uint64_t> nan_samples_{0}, steps_{0}, bound_hits_{0}, bound_rays_{0};
  std::atomic<int32_t> max_layers_{0};
};

class CpuBackend final : public Backend {
 public:
  explicit CpuBackend(MultiPassLaunch launch) : launch_(launch) {}
  void set_step(const StepView&, const StepView*) override {}
  void render(const RenderParams& params, Method method, FrameImage& image) override {
    CpuLaunch launch(params.camera.width, params.camera.height, image);
    run_frame(launch, params, method, AmrStorage::linear, launch_);
    launch.finish();
  }

 private:
  MultiPassLaunch launch_;
};

}  // namespace

std::unique_ptr<Backend> make_cpu_backend(const DeviceOptions& options) {
  if (options.amr_storage && *options.amr_storage != AmrStorage::linear) {
    fail(ExitCode::usage,
         "--amr-storage {}: texture storages exist only on the GPU (--device cuda); the CPU reads "
         "the AMR samples linearly",
         amr_storage_name(*options.amr_storage));
  }
  return std::make_unique<CpuBackend>(
      options.multi_pass_launch.value_or(MultiPassLaunch::one_kernel));
}

}  // namespace hv
