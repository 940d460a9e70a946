// The frame loop's FrameStepSource over the three-level cache (lib/stream/step_cache.h): the loop's
// schedule becomes the cache's priority, so the cache thread reads (and, with a GPU level,
// uploads) exactly the steps the next frames need while the current frame renders. Frames the
// loop will skip (their files exist) are marked kSkippedFrame and cost nothing.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "render/frame_loop.h"
#include "stream/device_level.h"
#include "stream/step_cache.h"

namespace hv {

struct CacheSettings {
  uint64_t host_capacity = 0;     // --host-cache; 0: from the free host memory
  uint64_t device_capacity = 0;   // --gpu-cache; 0: from the free device memory
  DeviceLevel* device = nullptr;  // the GPU level (CUDA backend), null for the CPU backend
};

class CachedStepSource final : public FrameStepSource {
 public:
  CachedStepSource(StepLoader loader, int64_t step_count, CacheSettings settings);
  // Starts the cache (and its thread) for this schedule.
  void set_schedule(const std::vector<int64_t>& schedule) override;
  // Frames on the same step get the same owner (one lease). The view stays valid until an
  // acquire of a different step: the previous step is let go before that one is waited for,
  // so that a cache with room for a single step cannot deadlock on it.
  AcquiredStep acquire(int64_t frame, int64_t step) override;

  const StepCache* cache() const { return cache_.get(); }

 private:
  StepLoader loader_;
  int64_t step_count_;
  CacheSettings settings_;
  std::unique_ptr<StepCache> cache_;
  std::shared_ptr<StepLease> held_;
};

}  // namespace hv
