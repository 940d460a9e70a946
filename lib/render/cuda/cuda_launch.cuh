// The CUDA side of "one launcher": cuda_parallel_for(n, fn) runs fn(i) for i in [0, n) as a
// grid, as hv::parallel_for does on the CPU pool; fn is the same HV_HOST_DEVICE code. Launch
// errors throw through HV_CUDA_CHECK.
#pragma once

#include <cuda_runtime.h>

#include <cstdint>

#include "core/cuda_check.h"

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

}  // namespace hv
