// The CPU backend behind the frame loop's FrameRenderer interface. Kept apart from
// frame_loop.cpp so that code using only the loop (tests with their own renderer) does not
// pull in the ray caster.
#include "render/frame_loop.h"

namespace hv {
namespace {

class CpuFrameRenderer final : public FrameRenderer {
 public:
  void set_step(const StepView& step, const StepView*) override { renderer_.set_step(step); }
  FrameImage render(const CameraView& camera, const RenderSettings& settings) override {
    return renderer_.render(camera, settings);
  }

 private:
  Renderer renderer_;
};

}  // namespace

std::unique_ptr<FrameRenderer> make_cpu_frame_renderer() {
  return std::make_unique<CpuFrameRenderer>();
}

}  // namespace hv
