// The CUDA backend: the kernels/ per-pixel functions the CPU backend runs, launched as CUDA
// grids (DESIGN.md decision 1). It keeps one step on the device (DeviceStep plus the AMR in the
// chosen storage), uploads the per-frame tables, launches the method and downloads the image.
// Only in builds with CUDA (HV_WITH_CUDA); the Renderer (renderer.h) owns one when asked to.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "kernels/render_params.h"
#include "render/renderer.h"

namespace hv {

// Where the AMR samples live on the GPU (paper section 7, Table 3): a linear device array read
// by software trilinear interpolation (as on the CPU), one texture object per patch, or one
// packed 3D texture atlas with gutters; the last two filter in hardware.
enum class AmrStorageChoice { linear, texture, packed };
AmrStorageChoice parse_amr_storage(const std::string& text);  // Error(usage) naming the text
const char* amr_storage_name(AmrStorageChoice storage);

// Multi-pass on the GPU: one launch per peeling pass (the paper's structure) or one kernel
// that loops over the peels per ray.
enum class MultiPassLaunch { per_pass, one_kernel };
MultiPassLaunch parse_multi_pass_launch(const std::string& text);
const char* multi_pass_launch_name(MultiPassLaunch launch);

struct CudaStepStats {
  double upload_ms = 0;       // host -> device, step arrays and AMR storage (incl. allocation)
  double amr_upload_ms = 0;   // of which the AMR storage: textures or atlas (packing included)
  double pack_ms = 0;         // host-side packing of the atlas (packed storage only)
  uint64_t device_bytes = 0;  // bytes held on the device for the step
  uint64_t amr_bytes = 0;     // of which the AMR storage
};

struct CudaFrameTimes {
  double upload_ms = 0;    // per-frame tables (transfer function, BVHs when new)
  double render_ms = 0;    // kernels, by device events
  double download_ms = 0;  // image back to the host
  int32_t passes = 0;      // multi-pass launches of the peel kernel
};

class CudaBackend {
 public:
  CudaBackend(AmrStorageChoice storage, MultiPassLaunch launch);
  ~CudaBackend();
  CudaBackend(const CudaBackend&) = delete;
  CudaBackend& operator=(const CudaBackend&) = delete;

  // Uploads the step (spans point to host memory) in the chosen AMR storage. With `resident`
  // (the same step already on this device: the step cache's L1 copy, which must outlive its
  // use here) nothing but the AMR storage is uploaded: the kernels read the resident arrays.
  void set_step(const StepView& host_step, const StepView* resident = nullptr);
  // Renders with `host_params` (spans point to host memory; the step must be the one set).
  void render(const RenderParams& host_params, Method method, FrameImage& image);

  const CudaStepStats& step_stats() const;
  const CudaFrameTimes& frame_times() const;

 private:
  struct State;
  std::unique_ptr<State> state_;
};

}  // namespace hv
