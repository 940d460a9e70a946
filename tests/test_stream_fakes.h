// Fakes for the stream tests: steps of chosen sizes whose values name their step, a loader
// with a delay and injected failures, and a device level that "uploads" into host memory.
#pragma once

#include <atomic>
#include <chrono>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "core/error.h"
#include "store/host_step.h"
#include "stream/device_level.h"
#include "stream/step_cache.h"

namespace hv::test {

// A step with `value_count` vertex values, each equal to the step index, so a view proves
// which step it holds; packed it takes value_count * 4 bytes rounded up to 256.
inline StepArrays make_fake_arrays(int64_t step, uint64_t value_count) {
  StepArrays arrays;
  arrays.step_index = step;
  arrays.time = 0.5 * static_cast<double>(step);
  arrays.field = "pressure";
  arrays.vertex_values.assign(value_count, static_cast<float>(step));
  arrays.value_min = arrays.value_max = static_cast<float>(step);
  return arrays;
}
inline HostStep make_fake_step(int64_t step, uint64_t value_count, bool page_locked = false) {
  return pack(make_fake_arrays(step, value_count), page_locked);
}

struct FakeLoader {
  std::function<uint64_t(int64_t)> value_count = [](int64_t) { return uint64_t{1024}; };
  std::chrono::microseconds delay{0};
  std::set<int64_t> corrupt;  // these steps throw corrupt_store
  std::atomic<int> calls{0};

  StepLoader loader() {
    return [this](int64_t step, LoadTimes& times, bool page_locked) {
      ++calls;
      if (delay.count() > 0) std::this_thread::sleep_for(delay);
      if (corrupt.count(step)) {
        fail(ExitCode::corrupt_store,
             "run.hvs/step_{:04d}.chunk: section 'values' fails its checksum", step);
      }
      HostStep host = make_fake_step(step, value_count(step), page_locked);
      times.bytes_read = host.bytes();
      times.read_s = 1e-3;
      times.decompress_s = 2e-3;
      return host;
    };
  }
};

// "Device" memory is host memory here; a view into it is checked against the buffer's range.
class FakeDeviceStep : public DeviceUpload {
 public:
  FakeDeviceStep(const HostStep& step, std::chrono::microseconds delay,
                 std::shared_ptr<std::atomic<uint64_t>> live = nullptr)
      : memory_(step.bytes()),
        view_(),
        bytes_(step.bytes()),
        delay_(delay),
        live_(std::move(live)) {
    if (step.bytes() > 0) std::memcpy(memory_.data(), step.buffer().data(), step.bytes());
    view_ = step.layout().view_at(memory_.data());
    static_cast<StepScalars&>(view_) = step;
    if (live_) *live_ += bytes_;
  }
  ~FakeDeviceStep() override {
    if (live_) *live_ -= bytes_;
  }
  void wait() override {
    if (delay_.count() > 0) std::this_thread::sleep_for(delay_);
  }
  StepView view() const override { return view_; }
  uint64_t bytes() const override { return bytes_; }
  const std::byte* begin() const { return memory_.data(); }
  const std::byte* end() const { return memory_.data() + memory_.size(); }

 private:
  std::vector<std::byte> memory_;
  StepView view_;
  uint64_t bytes_;
  std::chrono::microseconds delay_;
  std::shared_ptr<std::atomic<uint64_t>> live_;
};

class FakeDeviceLevel : public DeviceLevel {
 public:
  // `free_bytes` is what free_bytes() reports; `real_bytes` (0: unlimited) what the "device"
  // really holds: an upload beyond it throws DeviceOutOfMemory, as cudaMalloc would.
  explicit FakeDeviceLevel(uint64_t free_bytes, std::chrono::microseconds delay = {},
                           uint64_t real_bytes = 0)
      : free_(free_bytes), delay_(delay), real_(real_bytes) {}
  std::unique_ptr<DeviceUpload> upload(const HostStep& step) override {
    ++uploads;
    if (real_ != 0 && *live_ + step.bytes() > real_) {
      ++out_of_memory;
      throw DeviceOutOfMemory("cudaMallocAsync: cudaErrorMemoryAllocation (out of memory)");
    }
    return std::make_unique<FakeDeviceStep>(step, delay_, live_);
  }
  uint64_t free_bytes() const override { return free_; }
  std::string name() const override { return "fake device"; }
  std::atomic<int> uploads{0};
  std::atomic<int> out_of_memory{0};

 private:
  uint64_t free_;
  std::chrono::microseconds delay_;
  uint64_t real_;
  std::shared_ptr<std::atomic<uint64_t>> live_ = std::make_shared<std::atomic<uint64_t>>(0);
};

inline std::vector<int64_t> events_of(const std::vector<CacheEvent>& events,
                                      CacheEvent::Kind kind) {
  std::vector<int64_t> steps;
  for (const CacheEvent& event : events) {
    if (event.kind == kind) steps.push_back(event.step);
  }
  return steps;
}

}  // namespace hv::test
