#include "render/cached_step_source.h"

#include <utility>

namespace hv {

CachedStepSource::CachedStepSource(StepLoader loader, int64_t step_count, CacheSettings settings)
    : loader_(std::move(loader)), step_count_(step_count), settings_(settings) {}

void CachedStepSource::set_schedule(const std::vector<int64_t>& schedule) {
  held_.reset();
  cache_.reset();
  StepCacheOptions options;
  options.host_capacity = settings_.host_capacity;
  options.device_capacity = settings_.device_capacity;
  cache_ = std::make_unique<StepCache>(loader_, StepPriority::for_schedule(schedule, step_count_),
                                       options, settings_.device);
}

AcquiredStep CachedStepSource::acquire(int64_t frame, int64_t step) {
  HV_CHECK_MSG(cache_ != nullptr, "set_schedule must come before acquire");
  HV_CHECK(cache_->priority().step_of_frame(frame) == step);
  if (held_ && held_->step() != step) {
    held_->release();
    held_.reset();
  }
  // Every frame goes through the cache, so that its position (and so the prefetch) moves on
  // and the frame gets its own stats. For the step already held, the held lease stays the
  // owner: the loop sees the same owner and keeps the renderer's per-step data.
  StepLease lease = cache_->acquire_frame(frame);
  AcquiredStep out;
  out.step = step;
  out.time = lease.time();
  out.bytes_read = lease.stats().bytes_read;
  out.load_s = lease.stats().wait_s;
  out.cache = lease.stats();
  if (!held_) held_ = std::make_shared<StepLease>(std::move(lease));
  out.view = held_->host_view();
  if (held_->on_device()) out.device_view = held_->view();
  out.owner = held_;
  return out;
}

}  // namespace hv
