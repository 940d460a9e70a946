// The GPU's own ceilings, measured in the same run as the renderer's numbers (METHOD.md):
// pinned host-to-device bandwidth, pageable host-to-device, and device-to-device copy
// bandwidth (bytes read + written). Prints one JSON object.
//   bench_gpu_ceilings [--bytes N]
#include <cuda_runtime.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "core/cuda_check.h"

namespace {

float median(std::vector<float> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

template <typename Fn>
float time_ms(Fn&& fn, int repeats) {
  cudaEvent_t start, stop;
  HV_CUDA_CHECK(cudaEventCreate(&start));
  HV_CUDA_CHECK(cudaEventCreate(&stop));
  fn();  // warm-up
  HV_CUDA_CHECK(cudaDeviceSynchronize());
  std::vector<float> times;
  for (int r = 0; r < repeats; ++r) {
    HV_CUDA_CHECK(cudaEventRecord(start));
    fn();
    HV_CUDA_CHECK(cudaEventRecord(stop));
    HV_CUDA_CHECK(cudaEventSynchronize(stop));
    float ms = 0;
    HV_CUDA_CHECK(cudaEventElapsedTime(&ms, start, stop));
    times.push_back(ms);
  }
  cudaEventDestroy(start);
  cudaEventDestroy(stop);
  return median(times);
}

}  // namespace

int main(int argc, char** argv) {
  size_t bytes = size_t(1) << 30;
  for (int i = 1; i + 1 < argc; ++i)
    if (std::strcmp(argv[i], "--bytes") == 0) bytes = std::strtoull(argv[i + 1], nullptr, 10);
  try {
    cudaDeviceProp prop{};
    HV_CUDA_CHECK(cudaGetDeviceProperties(&prop, 0));
    void* pinned = nullptr;
    HV_CUDA_CHECK(cudaHostAlloc(&pinned, bytes, cudaHostAllocDefault));
    std::memset(pinned, 1, bytes);
    std::vector<char> pageable(bytes, 2);
    void* a = nullptr;
    void* b = nullptr;
    HV_CUDA_CHECK(cudaMalloc(&a, bytes));
    HV_CUDA_CHECK(cudaMalloc(&b, bytes));
    HV_CUDA_CHECK(cudaMemset(a, 3, bytes));
    const float h2d_pinned = time_ms(
        [&] { HV_CUDA_CHECK(cudaMemcpyAsync(a, pinned, bytes, cudaMemcpyHostToDevice)); }, 10);
    const float d2h_pinned = time_ms(
        [&] { HV_CUDA_CHECK(cudaMemcpyAsync(pinned, a, bytes, cudaMemcpyDeviceToHost)); }, 10);
    const float h2d_pageable = time_ms(
        [&] { HV_CUDA_CHECK(cudaMemcpy(a, pageable.data(), bytes, cudaMemcpyHostToDevice)); }, 5);
    const float d2d =
        time_ms([&] { HV_CUDA_CHECK(cudaMemcpyAsync(b, a, bytes, cudaMemcpyDeviceToDevice)); }, 20);
    const double gb = static_cast<double>(bytes) / 1e9;
    std::printf(
        "{\"gpu\": \"%s\", \"bytes\": %zu, \"h2d_pinned_GBps\": %.2f, \"d2h_pinned_GBps\": %.2f, "
        "\"h2d_pageable_GBps\": %.2f, \"d2d_copy_GBps_read_plus_write\": %.1f}\n",
        prop.name, bytes, gb / (h2d_pinned / 1e3), gb / (d2h_pinned / 1e3),
        gb / (h2d_pageable / 1e3), 2 * gb / (d2d / 1e3));
    cudaFree(a);
    cudaFree(b);
    cudaFreeHost(pinned);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_gpu_ceilings: %s\n", e.what());
    return 1;
  }
  return 0;
}
