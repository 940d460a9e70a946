#include "stream/step_cache.h"

#include <algorithm>
#include <chrono>
#include <exception>
#include <utility>

#include <spdlog/spdlog.h>

#include "core/parse.h"
#include "stream/memory_budget.h"

namespace hv {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Events are for tests and short diagnostics; a long batch run keeps only the first ones.
constexpr size_t kMaxEvents = 1 << 16;

}  // namespace

// State of one step in the two levels. Invariants: `host` and `loading` exclude each other;
// `device` and `uploading` too; an upload runs only from a resident host copy.
struct StepCache::Entry {
  std::shared_ptr<const HostStep> host;  // L2 copy
  std::shared_ptr<DeviceUpload> device;  // L1 copy, complete
  bool loading = false;
  bool uploading = false;
  bool failed = false;
  ExitCode error_code = ExitCode::runtime;
  std::string error;
  int leases = 0;
  int waiters = 0;     // acquires blocked on this step: fetched before anything else
  uint64_t bytes = 0;  // the step's buffer size, once known
  LoadTimes load;      // the load (and upload) that brought the current copy up
  double upload_s = 0.0;
  bool load_reported = true;    // the read's times went into some acquire's stats
  bool upload_reported = true;  // the upload's time too
  double time = 0.0;            // the step's metadata, kept when its copies are evicted
  std::string field;
};

const char* cache_level_name(CacheLevel level) {
  switch (level) {
    case CacheLevel::l1:
      return "L1";
    case CacheLevel::l2:
      return "L2";
    case CacheLevel::disk:
      return "disk";
  }
  return "?";
}

// ---- StepLease --------------------------------------------------------------------------------

StepLease::StepLease(StepLease&& other) noexcept
    : cache_(std::exchange(other.cache_, nullptr)),
      step_(other.step_),
      view_(other.view_),
      host_view_(other.host_view_),
      stats_(other.stats_),
      time_(other.time_),
      field_(std::move(other.field_)),
      host_(std::move(other.host_)),
      device_(std::move(other.device_)) {}

StepLease& StepLease::operator=(StepLease&& other) noexcept {
  if (this != &other) {
    release();
    cache_ = std::exchange(other.cache_, nullptr);
    step_ = other.step_;
    view_ = other.view_;
    host_view_ = other.host_view_;
    stats_ = other.stats_;
    time_ = other.time_;
    field_ = std::move(other.field_);
    host_ = std::move(other.host_);
    device_ = std::move(other.device_);
  }
  return *this;
}

void StepLease::release() {
  if (cache_ == nullptr) return;
  cache_->release(step_);
  cache_ = nullptr;
  host_.reset();
  device_.reset();
}

// ---- StepCache --------------------------------------------------------------------------------

StepCache::StepCache(StepLoader loader, StepPriority priority, StepCacheOptions options,
                     DeviceLevel* device)
    : loader_(std::move(loader)), priority_(std::move(priority)), device_(device) {
  HV_CHECK(loader_);
  host_capacity_ = options.host_capacity != 0 ? options.host_capacity
                                              : default_host_cache_bytes(available_host_memory());
  if (host_capacity_ == 0) {
    fail(ExitCode::runtime,
         "cannot find the free host memory; set the host cache size (--host-cache)");
  }
  if (device_ != nullptr) {
    device_capacity_ = options.device_capacity != 0
                           ? options.device_capacity
                           : default_device_cache_bytes(device_->free_bytes());
    if (device_capacity_ == 0) {
      fail(ExitCode::runtime, "no free memory on {}; set the GPU cache size (--gpu-cache)",
           device_->name());
    }
  }
  entries_.resize(static_cast<size_t>(std::max<int64_t>(priority_.step_count(), 0)));
  position_ = options.initial_position;
  spdlog::debug("step cache: host {} ({}), device {}", format_bytes(host_capacity_),
                device_ ? "page-locked" : "pageable",
                device_ ? format_bytes(device_capacity_) : std::string("none"));
  thread_ = std::thread([this] { run(); });
}

StepCache::~StepCache() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  work_cv_.notify_all();
  ready_cv_.notify_all();
  thread_.join();
}

StepLease StepCache::acquire_frame(int64_t frame) {
  HV_CHECK_MSG(priority_.has_schedule(), "acquire_frame needs a frame schedule");
  const int64_t step = priority_.step_of_frame(frame);
  HV_CHECK_MSG(step != kSkippedFrame, "frame {} was scheduled as skipped", frame);
  return acquire(step, frame);
}

StepLease StepCache::acquire_step(int64_t step) {
  HV_CHECK_MSG(!priority_.has_schedule(), "a cache with a frame schedule is read by frame");
  if (step < 0 || step >= priority_.step_count()) {
    fail(ExitCode::usage, "step {} is not in the store (steps 0 to {})", step,
         priority_.step_count() - 1);
  }
  return acquire(step, step);
}

StepLease StepCache::acquire(int64_t step, int64_t position) {
  const auto start = Clock::now();
  std::unique_lock lock(mutex_);
  position_ = position;
  ++changes_;
  work_cv_.notify_one();
  Entry& entry = entries_[static_cast<size_t>(step)];
  // With a device a step is ready when both copies are resident: kernels read the device copy,
  // the frame's preparation the host copy.
  auto ready = [&] { return entry.host != nullptr && (!device_ || entry.device != nullptr); };
  StepLoadStats stats;
  stats.step = step;
  stats.source = ready() ? (device_ ? CacheLevel::l1 : CacheLevel::l2)
                         : (entry.host ? CacheLevel::l2 : CacheLevel::disk);
  if (!ready() && !entry.failed) {
    ++entry.waiters;
    ready_cv_.wait(lock, [&] { return stop_ || entry.failed || ready(); });
    --entry.waiters;
  }
  if (entry.failed) throw Error(entry.error_code, entry.error);
  HV_CHECK(!stop_);
  ++entry.leases;
  ++changes_;  // the thread replans (and wait_idle waits for that)
  work_cv_.notify_one();
  StepLease lease;
  lease.cache_ = this;
  lease.step_ = step;
  // A lease pins the copies it holds (make_room skips steps with leases), so that what it keeps
  // alive is always inside the levels' accounting.
  lease.host_ = entry.host;
  lease.host_view_ = entry.host->view();
  lease.view_ = lease.host_view_;
  if (device_) {
    lease.device_ = entry.device;
    lease.view_ = entry.device->view();
  }
  lease.time_ = entry.time;
  lease.field_ = entry.field;
  if (!entry.load_reported) {
    entry.load_reported = true;
    stats.bytes_read = entry.load.bytes_read;
    stats.read_s = entry.load.read_s;
    stats.decompress_s = entry.load.decompress_s;
    stats.reconstruct_s = entry.load.reconstruct_s;
  }
  if (!entry.upload_reported) {
    entry.upload_reported = true;
    stats.upload_s = entry.upload_s;
  }
  stats.wait_s = seconds_since(start);
  lease.stats_ = stats;
  return lease;
}

void StepCache::release(int64_t step) {
  {
    std::lock_guard lock(mutex_);
    Entry& entry = entries_[static_cast<size_t>(step)];
    HV_CHECK(entry.leases > 0);
    --entry.leases;
    ++changes_;
  }
  work_cv_.notify_one();
}

void StepCache::wait_idle() {
  std::unique_lock lock(mutex_);
  idle_cv_.wait(lock, [&] { return stop_ || idle_at_ == changes_; });
}

CacheCounters StepCache::counters() const {
  std::lock_guard lock(mutex_);
  CacheCounters counters = counters_;
  counters.host_bytes = host_used_;
  counters.device_bytes = device_used_;
  return counters;
}

std::vector<CacheEvent> StepCache::events() const {
  std::lock_guard lock(mutex_);
  return events_;
}

std::vector<int64_t> StepCache::host_resident() const {
  std::lock_guard lock(mutex_);
  std::vector<int64_t> steps;
  for (size_t i = 0; i < entries_.size(); ++i) {
    if (entries_[i].host) steps.push_back(static_cast<int64_t>(i));
  }
  return steps;
}

uint64_t StepCache::device_capacity() const {
  std::lock_guard lock(mutex_);
  return device_capacity_;
}

std::vector<int64_t> StepCache::device_resident() const {
  std::lock_guard lock(mutex_);
  std::vector<int64_t> steps;
  for (size_t i = 0; i < entries_.size(); ++i) {
    if (entries_[i].device) steps.push_back(static_cast<int64_t>(i));
  }
  return steps;
}

void StepCache::record(CacheEvent::Kind kind, int64_t step) {
  if (events_.size() < kMaxEvents) events_.push_back({kind, step});
}

void StepCache::fail_step(int64_t step, ExitCode code, const std::string& message) {
  Entry& entry = entries_[static_cast<size_t>(step)];
  entry.failed = true;
  entry.error_code = code;
  entry.error = message;
  spdlog::debug("step cache: {}", message);
}

// ---- the cache thread -------------------------------------------------------------------------

void StepCache::run() {
  std::unique_lock lock(mutex_);
  while (!stop_) {
    const Action action = plan();
    if (action.kind == Action::none) {
      idle_at_ = changes_;
      idle_cv_.notify_all();
      const uint64_t seen = changes_;
      work_cv_.wait(lock, [&] { return stop_ || changes_ != seen; });
      continue;
    }
    if (action.kind == Action::load) {
      do_load(lock, action.step);
    } else {
      do_upload(lock, action.step);
    }
    ready_cv_.notify_all();
  }
  idle_cv_.notify_all();
}

// Walks the steps in fetch order and picks the first thing it may do: an upload of a step in
// L2 but not in L1, or a read of a step in neither. A level stops taking steps at the first one
// that does not fit even after evicting everything needed later; the walk ends when both have.
StepCache::Action StepCache::plan() {
  Action action;
  bool host_blocked = false;
  bool device_blocked = device_ == nullptr;
  auto consider = [&](int64_t step) {
    Entry& entry = entries_[static_cast<size_t>(step)];
    if (entry.failed || entry.loading || entry.uploading) return true;
    if (device_ != nullptr) {
      if (entry.device && entry.host) return true;
      if (entry.host) {
        if (device_blocked) return !host_blocked;
        if (entry.bytes > device_capacity_) {
          fail_step(step, ExitCode::usage,
                    fmt::format("step {} needs {} of GPU memory, but the GPU cache (--gpu-cache) "
                                "holds {}",
                                step, format_bytes(entry.bytes), format_bytes(device_capacity_)));
          ready_cv_.notify_all();
          return true;
        }
        if (make_room(Level::device, step, entry.bytes)) {
          entry.uploading = true;
          device_used_ += entry.bytes;
          counters_.peak_device_bytes = std::max(counters_.peak_device_bytes, device_used_);
          action = {Action::upload, step};
          return false;
        }
        device_blocked = true;
        return !host_blocked;
      }
    } else if (entry.host) {
      return true;
    }
    if (host_blocked) return !device_blocked;
    // Steps of a series are alike in size: make room for the largest seen so far before
    // reading, so that a read is rarely wasted; the exact size is checked once it is known.
    if (make_room(Level::host, step, largest_step_)) {
      entry.loading = true;
      action = {Action::load, step};
      return false;
    }
    host_blocked = true;
    return !device_blocked;
  };
  // Steps someone is waiting for come first (with several renderers, a wanted step may lie far
  // from the latest position), then the rest in priority order.
  for (size_t i = 0; i < entries_.size(); ++i) {
    if (entries_[i].waiters > 0 && !consider(static_cast<int64_t>(i))) return action;
  }
  priority_.for_each_in_order(position_, consider);
  return action;
}

uint64_t StepCache::urgency(int64_t step) const {
  if (entries_[static_cast<size_t>(step)].waiters > 0) return 0;
  const uint64_t urgency = priority_.urgency(step, position_);
  return urgency == kNeverNeeded ? kNeverNeeded : urgency + 1;
}

// Evicts from `level`, furthest-needed first, resident steps not in use and needed later than
// `step`, until `bytes` fit; evicts nothing and returns false when they cannot be made to fit.
bool StepCache::make_room(Level level, int64_t step, uint64_t bytes) {
  const bool host = level == Level::host;
  const uint64_t capacity = host ? host_capacity_ : device_capacity_;
  uint64_t& used = host ? host_used_ : device_used_;
  if (used + bytes <= capacity) return true;
  const uint64_t step_urgency = urgency(step);
  struct Candidate {
    uint64_t urgency;
    int64_t step;
  };
  std::vector<Candidate> candidates;
  uint64_t evictable = 0;
  for (size_t i = 0; i < entries_.size(); ++i) {
    const Entry& entry = entries_[i];
    const bool resident = host ? entry.host != nullptr : entry.device != nullptr;
    if (!resident) continue;
    // A lease pins both copies; an upload in flight reads the host copy.
    const bool pinned = entry.leases > 0 || (host && entry.uploading);
    if (pinned) continue;
    const uint64_t candidate_urgency = urgency(static_cast<int64_t>(i));
    if (candidate_urgency <= step_urgency) continue;
    candidates.push_back({candidate_urgency, static_cast<int64_t>(i)});
    evictable += entry.bytes;
  }
  if (used + bytes > capacity + evictable) return false;
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.urgency > b.urgency; });
  for (const Candidate& candidate : candidates) {
    if (used + bytes <= capacity) break;
    Entry& entry = entries_[static_cast<size_t>(candidate.step)];
    used -= entry.bytes;
    if (host) {
      entry.host.reset();
      ++counters_.host_evictions;
      record(CacheEvent::evict_host, candidate.step);
    } else {
      entry.device.reset();
      ++counters_.device_evictions;
      record(CacheEvent::evict_device, candidate.step);
    }
    // A step in neither level must be read again; its next read reports its own times.
  }
  HV_CHECK(used + bytes <= capacity);
  return true;
}

void StepCache::do_load(std::unique_lock<std::mutex>& lock, int64_t step) {
  ++counters_.loads;
  record(CacheEvent::load, step);
  lock.unlock();
  LoadTimes times;
  HostStep host_step;
  ExitCode error_code = ExitCode::ok;
  std::string error;
  try {
    // Read straight into the step's one buffer, page-locked when a GPU level will copy it.
    host_step = loader_(step, times, device_ != nullptr);
  } catch (const Error& e) {
    error_code = e.code();
    error = fmt::format("step {}: {}", step, e.what());
  } catch (const std::exception& e) {
    error_code = ExitCode::runtime;
    error = fmt::format("step {}: {}", step, e.what());
  }
  const uint64_t bytes = error.empty() ? host_step.bytes() : 0;
  lock.lock();
  Entry& entry = entries_[static_cast<size_t>(step)];
  entry.loading = false;
  if (!error.empty()) {
    fail_step(step, error_code, error);
    return;
  }
  if (bytes > host_capacity_) {
    fail_step(step, ExitCode::usage,
              fmt::format("step {} needs {} of host memory, but the host cache (--host-cache) "
                          "holds {}",
                          step, format_bytes(bytes), format_bytes(host_capacity_)));
    return;
  }
  largest_step_ = std::max(largest_step_, bytes);
  if (!make_room(Level::host, step, bytes)) {
    // Larger than the room made before the read, and what else is resident is needed sooner:
    // drop it; the next plan reserves room for this size before reading it again.
    ++counters_.discarded_loads;
    return;
  }
  host_used_ += bytes;
  counters_.peak_host_bytes = std::max(counters_.peak_host_bytes, host_used_);
  entry.time = host_step.time;
  entry.field = host_step.field;
  entry.host = std::make_shared<const HostStep>(std::move(host_step));
  entry.bytes = bytes;
  entry.load = times;
  entry.load_reported = false;
}

void StepCache::do_upload(std::unique_lock<std::mutex>& lock, int64_t step) {
  ++counters_.uploads;
  record(CacheEvent::upload, step);
  Entry& entry = entries_[static_cast<size_t>(step)];
  const std::shared_ptr<const HostStep> host = entry.host;
  const uint64_t bytes = entry.bytes;
  lock.unlock();
  const auto start = Clock::now();
  std::shared_ptr<DeviceUpload> device;
  std::string error;
  bool out_of_memory = false;
  try {
    device = device_->upload(*host);
    device->wait();
  } catch (const DeviceOutOfMemory& e) {
    out_of_memory = true;
    error = e.what();
  } catch (const std::exception& e) {
    error = fmt::format("step {}: upload to {} failed: {}", step, device_->name(), e.what());
  }
  if (!error.empty()) device.reset();  // a failed upload frees what it took, before the retry
  const double upload_s = seconds_since(start);
  lock.lock();
  entry.uploading = false;
  if (out_of_memory) {
    device_used_ -= bytes;
    // The GPU holds less than L1's capacity (other programs, fragmentation): L1 shrinks to what
    // it holds now (at least this step) and the next plan evicts to fit and retries. With
    // nothing else held, the step alone does not fit: it fails.
    if (device_used_ == 0) {
      fail_step(step, ExitCode::runtime,
                fmt::format("step {} needs {} of GPU memory, and {} has no room for it even with "
                            "nothing else cached: {}",
                            step, format_bytes(bytes), device_->name(), error));
      return;
    }
    const uint64_t shrunk = std::max(device_used_, bytes);
    spdlog::warn(
        "GPU cache: {} ran out of memory uploading step {} ({}); the GPU cache shrinks "
        "from {} to {}",
        device_->name(), step, format_bytes(bytes), format_bytes(device_capacity_),
        format_bytes(shrunk));
    device_capacity_ = shrunk;
    ++counters_.device_shrinks;
    return;
  }
  if (!error.empty()) {
    device_used_ -= bytes;
    fail_step(step, ExitCode::runtime, error);
    return;
  }
  entry.device = std::move(device);
  entry.upload_s = upload_s;
  entry.upload_reported = false;
}

}  // namespace hv
