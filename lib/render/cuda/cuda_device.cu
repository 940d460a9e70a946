// GPU discovery for the CUDA build (the build without CUDA uses lib/render/cuda_none.cpp).
#include <cuda_runtime.h>

#include "render/cuda_device.h"

namespace hv {

std::optional<CudaDeviceInfo> find_cuda_device(std::string* why_not) {
  int count = 0;
  const cudaError_t error = cudaGetDeviceCount(&count);
  if (error != cudaSuccess || count == 0) {
    if (why_not != nullptr)
      *why_not = error != cudaSuccess
                     ? std::string("no usable CUDA device: ") + cudaGetErrorString(error)
                     : std::string("no CUDA device found");
    cudaGetLastError();  // clear the sticky error so later calls are not confused
    return std::nullopt;
  }
  CudaDeviceInfo info;
  cudaDeviceProp prop{};
  if (cudaGetDeviceProperties(&prop, 0) != cudaSuccess || cudaSetDevice(0) != cudaSuccess) {
    if (why_not != nullptr) *why_not = "the CUDA device could not be opened";
    cudaGetLastError();
    return std::nullopt;
  }
  info.device = 0;
  info.name = prop.name;
  info.compute_major = prop.major;
  info.compute_minor = prop.minor;
  info.multiprocessors = prop.multiProcessorCount;
  size_t free_bytes = 0, total_bytes = 0;
  if (cudaMemGetInfo(&free_bytes, &total_bytes) == cudaSuccess) {
    info.free_bytes = free_bytes;
    info.total_bytes = total_bytes;
  }
  return info;
}

bool built_with_cuda() {
  return true;
}

int cuda_device_count() {
  int count = 0;
  if (cudaGetDeviceCount(&count) != cudaSuccess) {
    cudaGetLastError();
    return 0;
  }
  return count;
}

}  // namespace hv
