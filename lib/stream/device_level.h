// The hook through which the cache's GPU level (L1) moves steps to the device. The CUDA backend
// implements DeviceLevel; the cache calls it only from its own thread, never from the render
// thread, so a render never waits on a copy other than the one for the step it needs.
//
// Contract for an implementation:
//  - upload() starts copying `step.buffer()` (pinned host memory) into one device allocation of
//    step.bytes() on the backend's copy stream, records an event after the copy and returns at
//    once; `step` stays alive and unchanged until the returned DeviceUpload's wait() has returned.
//  - DeviceUpload::wait() blocks until that event has completed (cudaEventSynchronize), and throws
//    hv::Error on a failed copy. view() is step.layout().view_at(device pointer): valid on the
//    device after wait(). Destroying the DeviceUpload frees the device memory (the cache does that
//    only when no render uses it).
//  - free_bytes() reports the device's free memory (cudaMemGetInfo), from which --gpu-cache
//    defaults.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "core/error.h"
#include "kernels/step_view.h"
#include "store/host_step.h"

namespace hv {

// upload() or wait() throw DeviceOutOfMemory (core/error.h) when the device has no memory for
// the step: the cache then shrinks its GPU level and retries (any other Error fails the step).

class DeviceUpload {
 public:
  virtual ~DeviceUpload() = default;
  virtual void wait() = 0;
  virtual StepView view() const = 0;
  virtual uint64_t bytes() const = 0;
};

class DeviceLevel {
 public:
  virtual ~DeviceLevel() = default;
  virtual std::unique_ptr<DeviceUpload> upload(const HostStep& step) = 0;
  virtual uint64_t free_bytes() const = 0;
  virtual std::string name() const = 0;  // for logs, e.g. "NVIDIA H100 80GB HBM3"
};

}  // namespace hv
