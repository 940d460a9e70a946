// DeviceStep: one time step in GPU memory. All arrays of a HostStep go into one device
// allocation (each array 256-byte aligned), and view() is a StepView whose spans point there,
// ready to pass by value to a kernel. Uploads are asynchronous on the given stream when the
// host memory is pinned. Only in builds with the CUDA backend.
#pragma once

#include <cstdint>

#include "store/host_step.h"
#include "kernels/step_view.h"

namespace hv {

class DeviceStep {
 public:
  DeviceStep() = default;
  ~DeviceStep();
  DeviceStep(DeviceStep&& other) noexcept;
  DeviceStep& operator=(DeviceStep&& other) noexcept;
  DeviceStep(const DeviceStep&) = delete;
  DeviceStep& operator=(const DeviceStep&) = delete;

  // `stream` is a cudaStream_t (nullptr: the default stream, synchronous for pageable memory).
  // The spans of `host` point to host memory; scalars (domain, range, storage) are copied.
  static DeviceStep upload(const StepView& host, void* stream = nullptr);
  static DeviceStep upload(const HostStep& host, void* stream = nullptr) {
    return upload(host.view(), stream);
  }
  // Bytes upload() would allocate for `host` (to check a cache level's capacity first).
  static uint64_t bytes_for(const StepView& host);
  static uint64_t bytes_for(const HostStep& host) { return bytes_for(host.view()); }

  const StepView& view() const { return view_; }
  uint64_t bytes() const { return bytes_; }
  bool empty() const { return base_ == nullptr; }

 private:
  void release();
  void* base_ = nullptr;
  uint64_t bytes_ = 0;
  StepView view_;
};

}  // namespace hv
