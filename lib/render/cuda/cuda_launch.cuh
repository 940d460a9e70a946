// The CUDA side of "one launcher": cuda_parallel_for(n, fn) runs fn(i) for i in [0, n) as a
// grid, as hv::parallel_for does on the CPU pool, and the pixel kernels run the frame driver's
// passes (kernels/pixel_passes.h) over a 2D grid of 16x8-pixel blocks, summing the per-ray
// counters once per block. fn and the passes are the same HV_HOST_DEVICE code the CPU runs.
// Launch errors throw through HV_CUDA_CHECK.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "core/cuda_check.h"
#include "kernels/render_params.h"

namespace hv {

template <typename Fn>
__global__ void for_each_index_kernel(int64_t count, Fn fn) {
  const int64_t i = static_cast<int64_t>(blockIdx.x) * blockDim.x + threadIdx.x;
  if (i < count) fn(i);
}

template <typename Fn>
void cuda_parallel_for(int64_t count, Fn fn, cudaStream_t stream = nullptr, int block = 128) {
  if (count <= 0) return;
  const int64_t grid = (count + block - 1) / block;
  for_each_index_kernel<<<static_cast<unsigned>(grid), block, 0, stream>>>(count, fn);
  HV_CUDA_CHECK(cudaGetLastError());
}

// The counters of a frame on the device (what the kernels report; the host reads them back).
struct FrameCounters {
  unsigned long long nan_samples;
  unsigned long long steps;
  unsigned long long bound_hits;
  unsigned long long bound_rays;  // pixels with a bound hit
  unsigned int max_layers;
  unsigned int counted;  // pixel_count_kernel: pixels whose pass returned true
};

inline constexpr int kPixelBlockX = 16, kPixelBlockY = 8;

// Sums the block's counters in shared memory, then once into the frame's.
__device__ inline void add_counters(FrameCounters* counters, const PixelStats& st) {
  __shared__ unsigned long long s_nan, s_steps, s_bounds, s_bound_rays;
  __shared__ unsigned int s_layers;
  const bool first = threadIdx.x == 0 && threadIdx.y == 0;
  if (first) {
    s_nan = 0;
    s_steps = 0;
    s_bounds = 0;
    s_bound_rays = 0;
    s_layers = 0;
  }
  __syncthreads();
  if (st.nan_samples) atomicAdd(&s_nan, static_cast<unsigned long long>(st.nan_samples));
  if (st.steps) atomicAdd(&s_steps, static_cast<unsigned long long>(st.steps));
  if (st.bound_hits) atomicAdd(&s_bounds, static_cast<unsigned long long>(st.bound_hits));
  if (st.bound_hits) atomicAdd(&s_bound_rays, 1ull);
  if (st.layers) atomicMax(&s_layers, st.layers);
  __syncthreads();
  if (first) {
    if (s_nan) atomicAdd(&counters->nan_samples, s_nan);
    if (s_steps) atomicAdd(&counters->steps, s_steps);
    if (s_bounds) atomicAdd(&counters->bound_hits, s_bounds);
    if (s_bound_rays) atomicAdd(&counters->bound_rays, s_bound_rays);
    if (s_layers) atomicMax(&counters->max_layers, s_layers);
  }
}

template <typename Pass>
__global__ void pixel_kernel(const Pass pass, int width, int height) {
  const int px = blockIdx.x * blockDim.x + threadIdx.x;
  const int py = blockIdx.y * blockDim.y + threadIdx.y;
  if (px < width && py < height) pass(px, py, int64_t(py) * width + px);
}

template <typename Pass>
__global__ void pixel_counted_kernel(const Pass pass, int width, int height,
                                     FrameCounters* counters) {
  const int px = blockIdx.x * blockDim.x + threadIdx.x;
  const int py = blockIdx.y * blockDim.y + threadIdx.y;
  PixelStats st;
  if (px < width && py < height) pass(px, py, int64_t(py) * width + px, st);
  add_counters(counters, st);
}

template <typename Pass>
__global__ void pixel_count_kernel(const Pass pass, int width, int height,
                                   FrameCounters* counters) {
  const int px = blockIdx.x * blockDim.x + threadIdx.x;
  const int py = blockIdx.y * blockDim.y + threadIdx.y;
  if (px < width && py < height && pass(px, py, int64_t(py) * width + px)) {
    atomicAdd(&counters->counted, 1u);
  }
}

}  // namespace hv
