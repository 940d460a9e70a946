// HV_CUDA_CHECK(expr): a CUDA runtime call that fails throws hv::Error(runtime) with the
// expression, the CUDA error and file:line; an allocation that fails for lack of memory throws
// DeviceOutOfMemory (an Error(runtime)) with the error cleared, so that a caller may free memory
// and retry. Only for code compiled with the CUDA runtime.
#pragma once

#include <cuda_runtime.h>

#include <string>

#include "core/error.h"

namespace hv {

[[noreturn]] inline void cuda_failed(const char* expr, cudaError_t error, const char* file,
                                     int line) {
  std::string message = std::string("CUDA call failed: ") + expr + ": " + cudaGetErrorName(error) +
                        " (" + cudaGetErrorString(error) + ") at " + file + ":" +
                        std::to_string(line);
  if (error == cudaErrorMemoryAllocation) {
    cudaGetLastError();  // not sticky: clear it so that a retry starts clean
    throw DeviceOutOfMemory(message + "; the GPU is out of memory");
  }
  throw Error(ExitCode::runtime, message);
}

}  // namespace hv

#define HV_CUDA_CHECK(expr)                                         \
  do {                                                              \
    const cudaError_t hv_cuda_error_ = (expr);                      \
    if (hv_cuda_error_ != cudaSuccess)                              \
      ::hv::cuda_failed(#expr, hv_cuda_error_, __FILE__, __LINE__); \
  } while (0)
