// The CUDA backend behind the frame loop's FrameRenderer interface: the same Renderer with its
// per-pixel work moved to the GPU (Renderer::use_cuda). In a build without CUDA, or on a
// machine without a GPU, making one is a clear error (usage / runtime).
#include "render/frame_loop.h"

namespace hv {
namespace {

class CudaFrameRenderer final : public FrameRenderer {
 public:
  explicit CudaFrameRenderer(const GpuOptions& options) { renderer_.use_cuda(options); }
  void set_step(const StepView& step, const StepView* device_copy) override {
    renderer_.set_step(step, device_copy);
  }
  FrameImage render(const CameraView& camera, const RenderSettings& settings) override {
    return renderer_.render(camera, settings);
  }

 private:
  Renderer renderer_;
};

}  // namespace

std::unique_ptr<FrameRenderer> make_cuda_frame_renderer(const GpuOptions& options) {
  return std::make_unique<CudaFrameRenderer>(options);
}

}  // namespace hv
