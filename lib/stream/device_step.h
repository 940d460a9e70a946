// DeviceStep: one time step in GPU memory, in the layout of a HostStep (store/host_step.h) at a
// device address: one stream-ordered allocation, every array at the offset the host buffer has
// it, so that view() is a StepView ready to pass by value to a kernel. From a HostStep the upload
// is one copy of the whole buffer; from any StepView (a step built in code) one copy per array
// into the same layout. Copies are asynchronous on `stream` (a cudaStream_t; nullptr is the
// default stream) when the host memory is page-locked. Only in builds with the CUDA runtime.
#pragma once

#include <cstdint>

#include "kernels/step_view.h"
#include "store/host_step.h"

namespace hv {

class DeviceStep {
 public:
  DeviceStep() = default;
  ~DeviceStep();
  DeviceStep(DeviceStep&& other) noexcept;
  DeviceStep& operator=(DeviceStep&& other) noexcept;
  DeviceStep(const DeviceStep&) = delete;
  DeviceStep& operator=(const DeviceStep&) = delete;

  // Scalars (domain, range, counts) are copied; the spans point to device memory. Throws
  // DeviceOutOfMemory when the device has no room, Error(runtime) on other CUDA failures.
  static DeviceStep upload(const HostStep& host, void* stream = nullptr);
  static DeviceStep upload(const StepView& host, void* stream = nullptr);
  // Bytes upload() allocates for `host` (to check a cache level's capacity first).
  static uint64_t bytes_for(const StepView& host) {
    return StepLayout::plan(counts_of(host)).bytes;
  }

  const StepView& view() const { return view_; }
  uint64_t bytes() const { return layout_.bytes; }
  bool empty() const { return base_ == nullptr; }

 private:
  static DeviceStep allocate(const StepView& scalars, const StepLayout& layout, void* stream);
  void release();
  void* base_ = nullptr;
  void* stream_ = nullptr;  // the stream the allocation is ordered on (freed there too)
  StepLayout layout_;
  StepView view_;
};

}  // namespace hv
