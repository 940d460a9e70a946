// What the program knows about the GPU: found at run time, so one binary serves machines with
// and without one. Built without CUDA, find_cuda_device() always answers "none".
#pragma once

#include <cstdint>
#include <optional>
#include <string>

namespace hv {

struct CudaDeviceInfo {
  int device = 0;
  std::string name;
  int compute_major = 0;
  int compute_minor = 0;
  int multiprocessors = 0;
  uint64_t total_bytes = 0;
  uint64_t free_bytes = 0;
};

// The first usable CUDA device, or nothing (no CUDA in this build, no driver, no device).
// `why_not` (optional) receives the reason when there is none.
std::optional<CudaDeviceInfo> find_cuda_device(std::string* why_not = nullptr);

bool built_with_cuda();

// How many CUDA devices this process sees (after CUDA_VISIBLE_DEVICES); 0 without CUDA, a
// driver or a device.
int cuda_device_count();

}  // namespace hv
