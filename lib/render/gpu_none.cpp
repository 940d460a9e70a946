// find_gpu() for builds without the CUDA backend; the CUDA build's lives in render/cuda/gpu.cu.
#ifndef HV_WITH_CUDA
#include "render/gpu.h"

namespace hv {

std::optional<GpuInfo> find_gpu(std::string* why_not) {
  if (why_not != nullptr) *why_not = "this build of hv has no CUDA backend (nvcc was not found)";
  return std::nullopt;
}

bool built_with_cuda() {
  return false;
}

}  // namespace hv
#endif
