// The GPU cache level over the CUDA runtime: DeviceLevel (stream/device_level.h) with one
// non-blocking copy stream of its own, so uploads overlap the renderer's kernels. Each step is
// one stream-ordered allocation (cudaMallocAsync; freed with cudaFreeAsync, which, unlike
// cudaFree, does not wait for the whole device), filled by one cudaMemcpyAsync from the
// page-locked L2 buffer, followed by an event that DeviceUpload::wait() synchronises on.
#pragma once

#include <memory>
#include <string>

#include "stream/device_level.h"

namespace hv {

// The level on the current CUDA device, or null when this build has no CUDA or no device is
// usable; `why_not` (optional) then receives the reason.
std::unique_ptr<DeviceLevel> make_cuda_device_level(std::string* why_not = nullptr);

}  // namespace hv
