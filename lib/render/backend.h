// A backend renders prepared frames of one step: the CPU pool (cpu_backend.cpp) or a CUDA device
// (cuda/cuda_backend.cu). Both run the kernels/ pixel passes through the one frame driver
// (frame_driver.h); the Renderer owns one, and make_backend in renderer.cpp is the only place
// that chooses.
#pragma once

#include <memory>

#include "kernels/render_params.h"
#include "render/render_options.h"
#include "render/renderer.h"

namespace hv {

class Backend {
 public:
  virtual ~Backend() = default;
  // The step whose frames follow (spans in host memory; `resident` the same step already on
  // this backend's device, or null).
  virtual void set_step(const StepView& host, const StepView* resident) = 0;
  // Fills image.rgba, image.depth and the counters of image.stats. `params` point to host
  // memory; the step must be the one set.
  virtual void render(const RenderParams& params, Method method, FrameImage& image) = 0;
  virtual DeviceTimes times() const { return {}; }
};

// The CPU pool; `launch` defaults to one-kernel. Error(usage) for a texture storage.
std::unique_ptr<Backend> make_cpu_backend(const DeviceOptions& options);
// The current CUDA device; storage defaults to texture, launch to per-pass. Error(usage) in a
// build without CUDA (render/cuda_none.cpp), Error(runtime) without a usable device.
std::unique_ptr<Backend> make_cuda_backend(const DeviceOptions& options);

}  // namespace hv
