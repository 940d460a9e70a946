// DeviceStep: a HostStep packed into one device allocation (see lib/render/cuda/device_step.h).
#include <cuda_runtime.h>

#include <type_traits>
#include <utility>

#include "core/cuda_check.h"
#include "render/cuda/device_step.h"

namespace hv {

namespace {

constexpr uint64_t kAlign = 256;

uint64_t aligned(uint64_t bytes) {
  return (bytes + kAlign - 1) / kAlign * kAlign;
}

// Walks the arrays of a StepView in a fixed order; `visit(host_bytes, size, assign)` is
// called for each so that sizing and copying share one list.
template <typename Visit>
void for_each_array(const StepView& host, StepView& view, Visit&& visit) {
  auto one = [&](const auto& host_span, auto& span) {
    using T = std::remove_const_t<std::remove_reference_t<decltype(*host_span.data())>>;
    visit(static_cast<const void*>(host_span.data()), host_span.size() * sizeof(T),
          [&](void* device) {
            span = Span<const T>(static_cast<const T*>(device), host_span.size());
          });
  };
  one(host.vertices, view.vertices);
  one(host.tets, view.tets);
  one(host.neighbors, view.neighbors);
  one(host.tet_block, view.tet_block);
  one(host.vertex_values, view.vertex_values);
  one(host.vertex_gradients, view.vertex_gradients);
  one(host.boundary, view.boundary);
  one(host.patches, view.patches);
  one(host.amr_values, view.amr_values);
  one(host.kd_nodes, view.kd_nodes);
}

}  // namespace

uint64_t DeviceStep::bytes_for(const StepView& host) {
  uint64_t total = 0;
  StepView scratch;
  for_each_array(host, scratch,
                 [&](const void*, uint64_t size, auto&&) { total += aligned(size); });
  return total;
}

DeviceStep DeviceStep::upload(const StepView& host, void* stream) {
  DeviceStep step;
  step.bytes_ = bytes_for(host);
  step.view_ = host;  // scalars (domain, range, counts); spans are replaced below
  if (step.bytes_ == 0) return step;
  HV_CUDA_CHECK(cudaMalloc(&step.base_, step.bytes_));
  auto* base = static_cast<char*>(step.base_);
  uint64_t offset = 0;
  const auto cuda_stream = static_cast<cudaStream_t>(stream);
  for_each_array(host, step.view_, [&](const void* src, uint64_t size, auto&& assign) {
    void* dst = base + offset;
    if (size > 0)
      HV_CUDA_CHECK(cudaMemcpyAsync(dst, src, size, cudaMemcpyHostToDevice, cuda_stream));
    assign(size > 0 ? dst : nullptr);
    offset += aligned(size);
  });
  return step;
}

void DeviceStep::release() {
  if (base_ != nullptr) cudaFree(base_);
  base_ = nullptr;
  bytes_ = 0;
  view_ = StepView{};
}

DeviceStep::~DeviceStep() {
  release();
}

DeviceStep::DeviceStep(DeviceStep&& other) noexcept
    : base_(std::exchange(other.base_, nullptr)),
      bytes_(std::exchange(other.bytes_, 0)),
      view_(std::exchange(other.view_, StepView{})) {}

DeviceStep& DeviceStep::operator=(DeviceStep&& other) noexcept {
  if (this != &other) {
    release();
    base_ = std::exchange(other.base_, nullptr);
    bytes_ = std::exchange(other.bytes_, 0);
    view_ = std::exchange(other.view_, StepView{});
  }
  return *this;
}

}  // namespace hv
