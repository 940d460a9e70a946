// [cuda] The step cache's GPU level: pinned L2 buffers, uploads on the level's own copy stream,
// device views that hold the step. Without a GPU each test says why and passes.
#include <cuda_runtime.h>

#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cuda_or_skip.h"
#include "render/cuda_device.h"
#include "stream/cuda_device_level.h"
#include "stream/step_cache.h"

using namespace hv;
using hv::test::have_cuda_device;

namespace {

StepArrays numbered_step(int64_t step, size_t count) {
  StepArrays host;
  host.step_index = step;
  host.time = static_cast<double>(step);
  host.field = std::string(1, 'p');  // (a one-char literal trips GCC 12's -Wrestrict)
  for (size_t i = 0; i < count; ++i)
    host.vertex_values.push_back(static_cast<float>(step) * 1000.0f + static_cast<float>(i));
  host.vertices.resize(count / 3, Vec3f{1, 2, 3});
  return host;
}

std::vector<float> read_back(const StepView& view) {
  std::vector<float> values(view.vertex_values.size());
  REQUIRE(cudaMemcpy(values.data(), view.vertex_values.data(), values.size() * sizeof(float),
                     cudaMemcpyDeviceToHost) == cudaSuccess);
  return values;
}

}  // namespace

TEST_CASE("the CUDA level uploads a packed step from page-locked memory", "[cuda][stream]") {
  if (!have_cuda_device()) return;
  std::string why;
  auto device = make_cuda_device_level(&why);
  REQUIRE(device != nullptr);
  CHECK(device->free_bytes() > 0);
  const HostStep packed = pack(numbered_step(3, 3000), true);
  CHECK(packed.buffer().page_locked());
  auto upload = device->upload(packed);
  upload->wait();
  CHECK(upload->bytes() == packed.bytes());
  const StepView view = upload->view();
  cudaPointerAttributes attributes{};
  REQUIRE(cudaPointerGetAttributes(&attributes, view.vertex_values.data()) == cudaSuccess);
  CHECK(attributes.type == cudaMemoryTypeDevice);
  const std::vector<float> values = read_back(view);
  REQUIRE(values.size() == 3000);
  int wrong = 0;
  for (size_t i = 0; i < values.size(); ++i) wrong += values[i] != 3000.0f + static_cast<float>(i);
  CHECK(wrong == 0);
}

TEST_CASE("the cache serves device views from L1 within its capacity", "[cuda][stream]") {
  if (!have_cuda_device()) return;
  auto device = make_cuda_device_level();
  REQUIRE(device != nullptr);
  StepLoader loader = [](int64_t step, LoadTimes&, bool page_locked) {
    return pack(numbered_step(step, 1 << 16), page_locked);
  };
  const uint64_t step_bytes = pack(numbered_step(0, 1 << 16)).bytes();
  std::vector<int64_t> schedule;
  for (int repeat = 0; repeat < 3; ++repeat)
    for (int64_t step = 0; step < 8; ++step) schedule.push_back(step);
  StepCache cache(loader, StepPriority::for_schedule(schedule, 8),
                  {.host_capacity = 4 * step_bytes, .device_capacity = 3 * step_bytes},
                  device.get());
  int wrong = 0;
  for (int64_t frame = 0; frame < static_cast<int64_t>(schedule.size()); ++frame) {
    StepLease lease = cache.acquire_frame(frame);
    const std::vector<float> values = read_back(lease.view());
    const float base = static_cast<float>(schedule[static_cast<size_t>(frame)]) * 1000.0f;
    wrong += values.size() != (1u << 16) || values[0] != base || values[100] != base + 100.0f;
  }
  CHECK(wrong == 0);
  const CacheCounters counters = cache.counters();
  CHECK(counters.peak_device_bytes <= 3 * step_bytes);
  CHECK(counters.peak_host_bytes <= 4 * step_bytes);
  CHECK(counters.uploads >= 8);
  CHECK(counters.device_evictions > 0);
}
