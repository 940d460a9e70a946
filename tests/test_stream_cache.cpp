// The three-level step cache against fake steps: fetch order, eviction, capacities, the step in
// use, oversize and unreadable steps, the device level, and concurrent use (also run under
// ThreadSanitizer by scripts/test).
#include <algorithm>
#include <atomic>
#include <chrono>
#include <future>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "core/parse.h"
#include "stream/step_cache.h"
#include "test_stream_fakes.h"

using namespace hv;
using test::events_of;
using test::FakeDeviceLevel;
using test::FakeLoader;

namespace {

// 1024 floats: a packed fake step takes exactly 4 KiB.
constexpr uint64_t kStepBytes = 4096;

std::vector<int64_t> iota_steps(int64_t count) {
  std::vector<int64_t> steps(static_cast<size_t>(count));
  for (int64_t i = 0; i < count; ++i) steps[static_cast<size_t>(i)] = i;
  return steps;
}

}  // namespace

TEST_CASE("batch mode fetches steps in exactly the order the frames need them", "[stream][cache]") {
  FakeLoader fake;
  const std::vector<int64_t> schedule{3, 1, 1, 4, 0, 5, 3, 2};
  StepCache cache(fake.loader(), StepPriority::for_schedule(schedule, 7),
                  {.host_capacity = 64 * kStepBytes});
  cache.wait_idle();
  CHECK(events_of(cache.events(), CacheEvent::load) == std::vector<int64_t>{3, 1, 4, 0, 5, 2});
  for (int64_t frame = 0; frame < static_cast<int64_t>(schedule.size()); ++frame) {
    StepLease lease = cache.acquire_frame(frame);
    CHECK(lease.step() == schedule[static_cast<size_t>(frame)]);
    CHECK(lease.stats().source == CacheLevel::l2);
    REQUIRE(lease.view().vertex_values.size() == 1024);
    CHECK(lease.view().vertex_values[1023] == static_cast<float>(lease.step()));
    CHECK(lease.time() == 0.5 * static_cast<double>(lease.step()));
    CHECK(lease.field() == "pressure");
  }
  CHECK(fake.calls == 6);  // step 6 is never used, steps used twice were read once
}

TEST_CASE("interactive mode fetches the nearest step first and forward on a tie",
          "[stream][cache]") {
  FakeLoader fake;
  StepCache cache(fake.loader(), StepPriority::nearest_first(10),
                  {.host_capacity = 64 * kStepBytes, .initial_position = 5});
  cache.wait_idle();
  CHECK(events_of(cache.events(), CacheEvent::load) ==
        std::vector<int64_t>{5, 6, 4, 7, 3, 8, 2, 9, 1, 0});
  CHECK(cache.acquire_step(9).stats().source == CacheLevel::l2);
  CHECK_THROWS_AS(cache.acquire_step(10), Error);
}

TEST_CASE("eviction takes the step needed furthest in the future", "[stream][cache]") {
  FakeLoader fake;
  StepCache cache(fake.loader(), StepPriority::for_schedule({0, 1, 2, 3, 0, 1}, 4),
                  {.host_capacity = 3 * kStepBytes});
  cache.wait_idle();
  // Full with 0, 1, 2; step 3 (frame 3) would need a step used before it: nothing evicted.
  CHECK(cache.host_resident() == std::vector<int64_t>{0, 1, 2});
  auto after_frame = [&](int64_t frame) {
    { StepLease lease = cache.acquire_frame(frame); }
    cache.wait_idle();
    return cache.host_resident();
  };
  CHECK(after_frame(0) == std::vector<int64_t>{0, 1, 2});
  // At frame 1: 0 is next needed at frame 4, the furthest, so it makes room for 3.
  CHECK(after_frame(1) == std::vector<int64_t>{1, 2, 3});
  // At frame 2: 1 (frame 5) is furthest and goes for 0 (frame 4).
  CHECK(after_frame(2) == std::vector<int64_t>{0, 2, 3});
  // At frame 3: 2 is never needed again and goes for 1.
  CHECK(after_frame(3) == std::vector<int64_t>{0, 1, 3});
  CHECK(after_frame(4) == std::vector<int64_t>{0, 1, 3});
  const std::vector<CacheEvent> expected{
      {CacheEvent::load, 0},       {CacheEvent::load, 1},       {CacheEvent::load, 2},
      {CacheEvent::evict_host, 0}, {CacheEvent::load, 3},       {CacheEvent::evict_host, 1},
      {CacheEvent::load, 0},       {CacheEvent::evict_host, 2}, {CacheEvent::load, 1}};
  CHECK(cache.events() == expected);
  CHECK(cache.acquire_frame(5).stats().source == CacheLevel::l2);
  CHECK(cache.counters().peak_host_bytes == 3 * kStepBytes);
}

TEST_CASE("the step in use is never evicted", "[stream][cache]") {
  FakeLoader fake;
  StepCache cache(fake.loader(), StepPriority::nearest_first(10),
                  {.host_capacity = 2 * kStepBytes});
  cache.wait_idle();
  CHECK(cache.host_resident() == std::vector<int64_t>{0, 1});
  StepLease held = cache.acquire_step(0);
  // Jumping to 5 makes step 0 the furthest; it is in use, so only step 1 may make room.
  StepLease jumped = cache.acquire_step(5);
  cache.wait_idle();
  CHECK(cache.host_resident() == std::vector<int64_t>{0, 5});
  CHECK(events_of(cache.events(), CacheEvent::evict_host) == std::vector<int64_t>{1});
  CHECK(held.view().vertex_values[0] == 0.0f);  // still the data of step 0
  CHECK(jumped.view().vertex_values[0] == 5.0f);
  held.release();
  cache.wait_idle();
  CHECK(cache.host_resident() == std::vector<int64_t>{5, 6});
  CHECK(events_of(cache.events(), CacheEvent::evict_host) == std::vector<int64_t>{1, 0});
}

TEST_CASE("capacities hold with steps of different sizes", "[stream][cache]") {
  FakeLoader fake;
  // 1, 2 or 3 KiB of values per step (packed sizes 1, 2, 3 KiB), so later steps can be larger
  // than those the room was made for.
  fake.value_count = [](int64_t step) { return static_cast<uint64_t>(256 * (1 + step % 3)); };
  std::mt19937 random(42);
  std::vector<int64_t> schedule(120);
  for (auto& step : schedule) step = static_cast<int64_t>(random() % 12);
  const uint64_t host_capacity = 8 * 1024;
  const uint64_t device_capacity = 5 * 1024;
  FakeDeviceLevel device(1ull << 30);
  StepCache cache(fake.loader(), StepPriority::for_schedule(schedule, 12),
                  {.host_capacity = host_capacity, .device_capacity = device_capacity}, &device);
  CHECK(cache.device_capacity() == device_capacity);
  for (int64_t frame = 0; frame < static_cast<int64_t>(schedule.size()); ++frame) {
    StepLease lease = cache.acquire_frame(frame);
    const int64_t step = schedule[static_cast<size_t>(frame)];
    REQUIRE(lease.view().vertex_values.size() == static_cast<uint64_t>(256 * (1 + step % 3)));
    CHECK(lease.view().vertex_values[0] == static_cast<float>(step));
  }
  const CacheCounters counters = cache.counters();
  CHECK(counters.peak_host_bytes <= host_capacity);
  CHECK(counters.peak_device_bytes <= device_capacity);
  CHECK(counters.host_bytes <= host_capacity);
  CHECK(counters.host_evictions > 0);  // the series is larger than both levels
  CHECK(counters.device_evictions > 0);
}

TEST_CASE("a step larger than a level is an error naming both sizes", "[stream][cache]") {
  FakeLoader fake;
  fake.value_count = [](int64_t step) { return uint64_t{step == 2 ? 4096u : 512u}; };
  SECTION("host level") {
    StepCache cache(fake.loader(), StepPriority::for_schedule(iota_steps(4), 4),
                    {.host_capacity = 8 * 1024});
    CHECK(cache.acquire_frame(1).view().vertex_values[0] == 1.0f);
    try {
      cache.acquire_frame(2);
      FAIL("an oversize step was served");
    } catch (const Error& e) {
      CHECK(e.code() == ExitCode::usage);
      const std::string message = e.what();
      CHECK(message.find("step 2") != std::string::npos);
      CHECK(message.find(format_bytes(16384)) != std::string::npos);
      CHECK(message.find(format_bytes(8192)) != std::string::npos);
      CHECK(message.find("--host-cache") != std::string::npos);
    }
    CHECK(cache.acquire_frame(3).view().vertex_values[0] == 3.0f);
    CHECK(cache.counters().peak_host_bytes <= 8 * 1024);
  }
  SECTION("device level") {
    FakeDeviceLevel device(1ull << 30);
    StepCache cache(fake.loader(), StepPriority::for_schedule(iota_steps(4), 4),
                    {.host_capacity = 1 << 20, .device_capacity = 4096}, &device);
    CHECK(cache.acquire_frame(0).view().vertex_values[0] == 0.0f);
    try {
      cache.acquire_frame(2);
      FAIL("an oversize step was served");
    } catch (const Error& e) {
      const std::string message = e.what();
      CHECK(message.find(format_bytes(16384)) != std::string::npos);
      CHECK(message.find(format_bytes(4096)) != std::string::npos);
      CHECK(message.find("--gpu-cache") != std::string::npos);
    }
    CHECK(cache.acquire_frame(3).view().vertex_values[0] == 3.0f);
  }
}

TEST_CASE("an unreadable step fails its frames only", "[stream][cache]") {
  FakeLoader fake;
  fake.corrupt = {3};
  const std::vector<int64_t> schedule{0, 1, 2, 3, 4, 3, 5};
  StepCache cache(fake.loader(), StepPriority::for_schedule(schedule, 6),
                  {.host_capacity = 2 * kStepBytes});
  int failures = 0;
  for (int64_t frame = 0; frame < static_cast<int64_t>(schedule.size()); ++frame) {
    try {
      StepLease lease = cache.acquire_frame(frame);
      CHECK(lease.view().vertex_values[0] == static_cast<float>(schedule[frame]));
    } catch (const Error& e) {
      ++failures;
      CHECK(schedule[static_cast<size_t>(frame)] == 3);
      CHECK(e.code() == ExitCode::corrupt_store);
      CHECK(std::string(e.what()).find("step 3: run.hvs/step_0003.chunk") != std::string::npos);
    }
  }
  CHECK(failures == 2);
  // A failed step is remembered, not read again for its second frame.
  CHECK(events_of(cache.events(), CacheEvent::load) == std::vector<int64_t>{0, 1, 2, 3, 4, 5});
}

TEST_CASE("the device level serves device views and reports each load once", "[stream][cache]") {
  FakeLoader fake;
  FakeDeviceLevel device(1ull << 30);
  const std::vector<int64_t> schedule{0, 0, 1, 2};
  StepCache cache(fake.loader(), StepPriority::for_schedule(schedule, 3),
                  {.host_capacity = 1 << 20, .device_capacity = 1 << 20}, &device);
  cache.wait_idle();
  CHECK(device.uploads == 3);
  CHECK(cache.device_resident() == std::vector<int64_t>{0, 1, 2});
  StepLease first = cache.acquire_frame(0);
  CHECK(first.stats().source == CacheLevel::l1);
  CHECK(first.stats().read_s == Approx(1e-3));
  CHECK(first.stats().decompress_s == Approx(2e-3));
  CHECK(first.stats().upload_s > 0.0);
  CHECK(first.stats().bytes_read == 4096);
  CHECK(first.view().vertex_values[5] == 0.0f);
  first.release();
  // The same step again (a held frame): its load was reported already.
  StepLease again = cache.acquire_frame(1);
  CHECK(again.stats().read_s == 0.0);
  CHECK(again.stats().upload_s == 0.0);
  CHECK(again.stats().bytes_read == 0);
  CHECK(cache.acquire_frame(3).view().vertex_values[0] == 2.0f);
}

TEST_CASE("with a device a step is served from both levels, its host copy pinned",
          "[stream][cache]") {
  FakeLoader fake;
  FakeDeviceLevel device(1ull << 30);
  StepCache cache(fake.loader(), StepPriority::for_schedule(iota_steps(8), 8),
                  {.host_capacity = 2 * kStepBytes, .device_capacity = 4 * kStepBytes}, &device);
  cache.wait_idle();
  // The frame's preparation reads the host copy: L1 runs ahead of L2 by nothing.
  CHECK(cache.device_resident() == std::vector<int64_t>{0, 1});
  CHECK(cache.host_resident() == std::vector<int64_t>{0, 1});
  for (int64_t frame = 0; frame < 8; ++frame) {
    StepLease lease = cache.acquire_frame(frame);
    REQUIRE(lease.on_device());
    CHECK(lease.view().vertex_values[0] == static_cast<float>(frame));
    CHECK(lease.host_view().vertex_values[0] == static_cast<float>(frame));
    CHECK(lease.view().vertex_values.data() != lease.host_view().vertex_values.data());
    // While the lease lives, later steps come up without evicting its copies.
    cache.wait_idle();
    const std::vector<int64_t> host = cache.host_resident();
    CHECK(std::find(host.begin(), host.end(), frame) != host.end());
  }
  CHECK(fake.calls == 8);  // nothing read twice
}

TEST_CASE("a GPU out of memory below the cache's capacity shrinks L1 and retries",
          "[stream][cache]") {
  FakeLoader fake;
  // The GPU claims room for 6 steps but holds only 3 (another program took the rest).
  FakeDeviceLevel device(1ull << 30, {}, 3 * kStepBytes);
  StepCache cache(fake.loader(), StepPriority::for_schedule(iota_steps(8), 8),
                  {.host_capacity = 8 * kStepBytes, .device_capacity = 6 * kStepBytes}, &device);
  cache.wait_idle();
  CHECK(device.out_of_memory >= 1);
  CHECK(cache.counters().device_shrinks == 1);
  CHECK(cache.device_capacity() == 3 * kStepBytes);
  CHECK(cache.device_resident() == std::vector<int64_t>{0, 1, 2});
  for (int64_t frame = 0; frame < 8; ++frame) {
    StepLease lease = cache.acquire_frame(frame);
    CHECK(lease.view().vertex_values[0] == static_cast<float>(frame));
  }
  CHECK(cache.counters().device_bytes <= 3 * kStepBytes);
}

TEST_CASE("a step the GPU cannot hold even alone fails with both sizes", "[stream][cache]") {
  FakeLoader fake;
  FakeDeviceLevel device(1ull << 30, {}, kStepBytes / 2);
  StepCache cache(fake.loader(), StepPriority::for_schedule(iota_steps(2), 2),
                  {.host_capacity = 4 * kStepBytes, .device_capacity = 4 * kStepBytes}, &device);
  try {
    cache.acquire_frame(0);
    FAIL("acquire should throw");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::runtime);
    CHECK_THAT(e.what(), Catch::Contains("step 0 needs 4.00 KiB of GPU memory") &&
                             Catch::Contains("no room for it even with nothing else cached"));
  }
}

TEST_CASE("a step not yet read is waited for and reported from disk", "[stream][cache]") {
  std::promise<void> gate;
  std::shared_future<void> opened = gate.get_future().share();
  StepLoader loader = [opened](int64_t step, LoadTimes&, bool) {
    opened.wait();
    return test::make_fake_step(step, 16);
  };
  StepCache cache(loader, StepPriority::for_schedule({0, 1}, 2), {.host_capacity = 1 << 20});
  std::thread opener([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    gate.set_value();
  });
  StepLease lease = cache.acquire_frame(0);
  opener.join();
  CHECK(lease.stats().source == CacheLevel::disk);
  CHECK(lease.stats().wait_s > 0.0);
  CHECK(lease.view().vertex_values[0] == 0.0f);
}

TEST_CASE("concurrent readers get the right steps within the capacities", "[stream][cache]") {
  FakeLoader fake;
  fake.delay = std::chrono::microseconds(300);
  fake.corrupt = {13};
  fake.value_count = [](int64_t step) { return static_cast<uint64_t>(256 * (1 + step % 4)); };
  const bool with_device = GENERATE(false, true);
  FakeDeviceLevel device(1ull << 30, std::chrono::microseconds(100));
  // Four readers hold at most four steps (4 KiB each at most): room for five.
  StepCache cache(fake.loader(), StepPriority::nearest_first(20),
                  {.host_capacity = 20 * 1024, .device_capacity = 20 * 1024},
                  with_device ? &device : nullptr);
  std::atomic<int> wrong{0};
  std::atomic<int> failures{0};
  std::vector<std::thread> readers;
  for (int reader = 0; reader < 4; ++reader) {
    readers.emplace_back([&, reader] {
      std::mt19937 random(static_cast<unsigned>(reader));
      for (int i = 0; i < 40; ++i) {
        const int64_t step = static_cast<int64_t>(random() % 20);
        try {
          StepLease lease = cache.acquire_step(step);
          const StepView view = lease.view();
          if (view.vertex_values.size() != static_cast<uint64_t>(256 * (1 + step % 4)) ||
              view.vertex_values[0] != static_cast<float>(step)) {
            ++wrong;
          }
        } catch (const Error& e) {
          if (step != 13 || e.code() != ExitCode::corrupt_store) ++wrong;
          ++failures;
        }
      }
    });
  }
  for (auto& reader : readers) reader.join();
  CHECK(wrong == 0);
  const CacheCounters counters = cache.counters();
  CHECK(counters.peak_host_bytes <= 20 * 1024);
  CHECK(counters.peak_device_bytes <= 20 * 1024);
  CHECK(counters.loads >= 19);
}
