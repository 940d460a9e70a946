#include "stream/device_step.h"

#ifdef HV_WITH_CUDA
#include <cuda_runtime.h>

#include <utility>

#include "core/cuda_check.h"

namespace hv {

DeviceStep DeviceStep::allocate(const StepView& scalars, const StepLayout& layout, void* stream) {
  DeviceStep step;
  step.layout_ = layout;
  step.stream_ = stream;
  if (layout.bytes > 0)
    HV_CUDA_CHECK(cudaMallocAsync(&step.base_, layout.bytes, static_cast<cudaStream_t>(stream)));
  step.view_ = layout.view_at(static_cast<const std::byte*>(step.base_));
  static_cast<StepScalars&>(step.view_) = scalars;
  return step;
}

DeviceStep DeviceStep::upload(const HostStep& host, void* stream) {
  DeviceStep step = allocate(host.view(), host.layout(), stream);
  if (host.bytes() > 0)
    HV_CUDA_CHECK(cudaMemcpyAsync(step.base_, host.buffer().data(), host.bytes(),
                                  cudaMemcpyHostToDevice, static_cast<cudaStream_t>(stream)));
  return step;
}

DeviceStep DeviceStep::upload(const StepView& host, void* stream) {
  DeviceStep step = allocate(host, StepLayout::plan(counts_of(host)), stream);
  for_each_step_array(host, [&](int i, const auto& span) {
    if (span.empty()) return;
    HV_CUDA_CHECK(cudaMemcpyAsync(
        static_cast<std::byte*>(step.base_) + step.layout_.arrays[i].offset, span.data(),
        span.size_bytes(), cudaMemcpyHostToDevice, static_cast<cudaStream_t>(stream)));
  });
  return step;
}

void DeviceStep::release() {
  if (base_ != nullptr) cudaFreeAsync(base_, static_cast<cudaStream_t>(stream_));
  base_ = nullptr;
  layout_ = StepLayout{};
  view_ = StepView{};
}

DeviceStep::~DeviceStep() {
  release();
}

DeviceStep::DeviceStep(DeviceStep&& other) noexcept
    : base_(std::exchange(other.base_, nullptr)),
      stream_(other.stream_),
      layout_(std::exchange(other.layout_, StepLayout{})),
      view_(std::exchange(other.view_, StepView{})) {}

DeviceStep& DeviceStep::operator=(DeviceStep&& other) noexcept {
  if (this != &other) {
    release();
    base_ = std::exchange(other.base_, nullptr);
    stream_ = other.stream_;
    layout_ = std::exchange(other.layout_, StepLayout{});
    view_ = std::exchange(other.view_, StepView{});
  }
  return *this;
}

}  // namespace hv
#endif
