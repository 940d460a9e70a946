// find_gpu() and make_cuda_backend() for builds without the CUDA backend; the CUDA build's live
// in render/cuda/gpu.cu and cuda_backend.cu.
#ifndef HV_WITH_CUDA
#include "core/error.h"
#include "render/backend.h"
#include "render/gpu.h"

namespace hv {

std::optional<GpuInfo> find_gpu(std::string* why_not) {
  if (why_not != nullptr) *why_not = "this build of hv has no CUDA backend (nvcc was not found)";
  return std::nullopt;
}

bool built_with_cuda() {
  return false;
}

std::unique_ptr<Backend> make_cuda_backend(const DeviceOptions&) {
  fail(ExitCode::usage,
       "--device cuda: this build of hv has no CUDA backend (nvcc was not found when it was "
       "built)");
}

}  // namespace hv
#endif
