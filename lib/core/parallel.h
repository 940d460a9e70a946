// CPU parallel-for over an index range on TBB's pool (a well-kept library; docs/dependencies.md).
// The CUDA backend launches the same per-index functions as a grid (render/cuda/cuda_launch.cuh).
#pragma once

#include <cstdint>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace hv {

// Limits the CPU pool to `threads` workers for the rest of the process (0: all cores).
void set_thread_count(int threads);
int thread_count();

// Calls fn(i) for every i in [begin, end), in parallel; `grain` indices per task at least.
template <typename Fn>
void parallel_for(int64_t begin, int64_t end, Fn&& fn, int64_t grain = 1) {
  if (end <= begin) return;
  tbb::parallel_for(tbb::blocked_range<int64_t>(begin, end, grain),
                    [&](const tbb::blocked_range<int64_t>& range) {
                      for (int64_t i = range.begin(); i != range.end(); ++i) fn(i);
                    });
}

}  // namespace hv
