// StepCache: the three-level cache of DESIGN.md decision 8 (paper section 6.1). L1 is device
// memory (present when a DeviceLevel is given), L2 is host memory (page-locked when a device is
// in use), and below them the store, reached through a StepLoader. One cache thread moves steps
// up by StepPriority: it reads the most urgent missing step through the loader into one L2
// buffer (the HostStep the reader fills), and (with a device) uploads it through the DeviceLevel;
// it evicts the resident step needed furthest in the future, never one in use, and only to make
// room for a step that is needed sooner. With a device a step is served when it is in both levels
// (kernels read L1, the frame's preparation L2). acquire() waits for its own step only (a condition
// per step state), never for the queue. When the GPU runs out of memory below the L1 capacity, L1
// shrinks to what it held and the upload is retried after evictions (device_shrinks counts it).
//
// Capacities are strict: bytes resident plus bytes reserved for a step being uploaded never
// exceed a level's capacity. A step whose buffer exceeds a level fails with an Error(usage)
// naming both sizes. A loader that throws fails that step only: every acquire
// of it rethrows the loader's error (its exit code and message), other steps are unaffected.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "core/error.h"
#include "store/host_step.h"
#include "stream/device_level.h"
#include "stream/step_priority.h"

namespace hv {

enum class CacheLevel { l1, l2, disk };
const char* cache_level_name(CacheLevel level);  // "L1", "L2", "disk"

// What the loader measured for one step (the store reader's ReadStats map onto it).
struct LoadTimes {
  uint64_t bytes_read = 0;
  double read_s = 0.0;
  double decompress_s = 0.0;
  double reconstruct_s = 0.0;
};

// Reads step `step` from the store (all of it that the scene needs) into its one buffer,
// page-locked when `page_locked` (the cache has a GPU level). Called on the cache thread only.
// Throws hv::Error when the step cannot be read.
using StepLoader = std::function<HostStep(int64_t step, LoadTimes& times, bool page_locked)>;

// What one acquire waited for and what the load that brought its step up cost. The load's
// times are reported once, by the first acquire of that load; later acquires of the same
// resident step report zeros, so summing over frames counts every load once.
struct StepLoadStats {
  int64_t step = -1;
  CacheLevel source = CacheLevel::disk;  // where the step was when acquire was called
  double wait_s = 0.0;                   // time acquire blocked
  uint64_t bytes_read = 0;
  double read_s = 0.0;
  double decompress_s = 0.0;
  double reconstruct_s = 0.0;  // the reader's reconstruction into the L2 buffer
  double upload_s = 0.0;
  double load_s() const { return read_s + decompress_s + reconstruct_s + upload_s; }
};

struct StepCacheOptions {
  uint64_t host_capacity = 0;    // L2 bytes; 0: default_host_cache_bytes(available memory)
  uint64_t device_capacity = 0;  // L1 bytes, with a device only; 0: from its free memory
  int64_t initial_position = 0;  // first frame (batch) or step (interactive) to prefetch for
};

// Counters for tests, benchmarks and the log.
struct CacheCounters {
  uint64_t loads = 0;
  uint64_t uploads = 0;
  uint64_t host_evictions = 0;
  uint64_t device_evictions = 0;
  uint64_t discarded_loads = 0;  // read, then found no room (a step larger than those before)
  uint64_t device_shrinks = 0;   // the GPU ran out of memory below the L1 capacity: L1 shrank
  uint64_t host_bytes = 0;
  uint64_t device_bytes = 0;
  uint64_t peak_host_bytes = 0;
  uint64_t peak_device_bytes = 0;
};

// One thing the cache thread did, in order (tests check the order of fetches and evictions).
struct CacheEvent {
  enum Kind { load, upload, evict_host, evict_device };
  Kind kind;
  int64_t step;
  bool operator==(const CacheEvent&) const = default;
};

class StepCache;

// A step in use: while a lease lives, its copies stay where they are. view() is the device view
// when the cache has a device level, the host view otherwise; host_view() is always the host
// copy, which a lease pins in both cases (the renderer prepares each frame on the host: the
// camera's cell, the per-step bounding volume hierarchies).
class StepLease {
 public:
  StepLease() = default;
  ~StepLease() { release(); }
  StepLease(StepLease&& other) noexcept;
  StepLease& operator=(StepLease&& other) noexcept;
  StepLease(const StepLease&) = delete;
  StepLease& operator=(const StepLease&) = delete;

  int64_t step() const { return step_; }
  const StepView& view() const { return view_; }
  const StepView& host_view() const { return host_view_; }
  bool on_device() const { return device_ != nullptr; }
  const StepLoadStats& stats() const { return stats_; }
  double time() const { return time_; }                // the step's simulation time
  const std::string& field() const { return field_; }  // the variable its values hold
  bool valid() const { return cache_ != nullptr; }
  void release();

 private:
  friend class StepCache;
  StepCache* cache_ = nullptr;
  int64_t step_ = -1;
  StepView view_;
  StepView host_view_;
  StepLoadStats stats_;
  double time_ = 0.0;
  std::string field_;
  std::shared_ptr<const HostStep> host_;
  std::shared_ptr<DeviceUpload> device_;
};

class StepCache {
 public:
  // `device` (may be null) must outlive the cache. Starts the cache thread.
  StepCache(StepLoader loader, StepPriority priority, StepCacheOptions options,
            DeviceLevel* device = nullptr);
  ~StepCache();
  StepCache(const StepCache&) = delete;
  StepCache& operator=(const StepCache&) = delete;

  // Batch: the step of frame `frame` of the schedule; the prefetch position moves to `frame`.
  StepLease acquire_frame(int64_t frame);
  // Interactive: step `step`; the prefetch position moves to it.
  StepLease acquire_step(int64_t step);

  // Blocks until the cache thread has nothing left that it may do at the current position.
  void wait_idle();

  const StepPriority& priority() const { return priority_; }
  bool uses_device() const { return device_ != nullptr; }
  uint64_t host_capacity() const { return host_capacity_; }
  uint64_t device_capacity() const;  // may shrink when the GPU runs out of memory
  CacheCounters counters() const;
  std::vector<CacheEvent> events() const;
  // Steps resident in L2 / L1 now, ascending.
  std::vector<int64_t> host_resident() const;
  std::vector<int64_t> device_resident() const;

 private:
  friend class StepLease;
  struct Entry;
  enum class Level { host, device };
  struct Action {
    enum Kind { none, load, upload } kind = none;
    int64_t step = -1;
  };

  StepLease acquire(int64_t step, int64_t position);
  void release(int64_t step);
  void run();
  Action plan();
  bool make_room(Level level, int64_t step, uint64_t bytes);
  uint64_t urgency(int64_t step) const;  // the priority's, with waited-for steps first
  void do_load(std::unique_lock<std::mutex>& lock, int64_t step);
  void do_upload(std::unique_lock<std::mutex>& lock, int64_t step);
  void fail_step(int64_t step, ExitCode code, const std::string& message);
  void record(CacheEvent::Kind kind, int64_t step);

  StepLoader loader_;
  StepPriority priority_;
  DeviceLevel* device_;
  uint64_t host_capacity_ = 0;
  uint64_t device_capacity_ = 0;

  mutable std::mutex mutex_;
  std::condition_variable work_cv_;   // wakes the cache thread: position or leases changed
  std::condition_variable ready_cv_;  // wakes acquirers: a step arrived or failed
  std::condition_variable idle_cv_;   // wakes wait_idle
  std::vector<Entry> entries_;
  int64_t position_ = 0;
  uint64_t changes_ = 0;      // bumped by every acquire and release
  uint64_t idle_at_ = ~0ull;  // changes_ when the thread last found nothing to do
  uint64_t largest_step_ = 0;
  uint64_t host_used_ = 0;  // resident plus reserved
  uint64_t device_used_ = 0;
  CacheCounters counters_;
  std::vector<CacheEvent> events_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace hv
