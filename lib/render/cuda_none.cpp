// find_cuda_device() and make_cuda_backend() for builds without the CUDA backend; the CUDA build's
// live in render/cuda/cuda_device.cu and cuda_backend.cu.
#ifndef HV_WITH_CUDA
#include "core/error.h"
#include "render/backend.h"
#include "render/cuda_device.h"

namespace hv {

std::optional<CudaDeviceInfo> find_cuda_device(std::string* why_not) {
  if (why_not != nullptr) *why_not = "this build of hv has no CUDA backend (nvcc was not found)";
  return std::nullopt;
}

bool built_with_cuda() {
  return false;
}

int cuda_device_count() {
  return 0;
}

std::unique_ptr<Backend> make_cuda_backend(const DeviceOptions&) {
  fail(ExitCode::usage,
       "--device cuda: this build of hv has no CUDA backend (nvcc was not found when it was "
       "built)");
}

}  // namespace hv
#endif
