#include "stream/packed_step.h"

#include <cstring>

#include "core/error.h"

namespace hv {
namespace {

uint64_t align_up(uint64_t value) {
  return (value + kPinnedAlignment - 1) / kPinnedAlignment * kPinnedAlignment;
}

// The element size and the host data of each array of a HostStep, in PackedArrayKind order.
struct Source {
  const void* data;
  uint64_t count;
  uint64_t element_size;
};

template <typename T>
Source source_of(const std::vector<T>& values) {
  return {values.data(), static_cast<uint64_t>(values.size()), sizeof(T)};
}

std::array<Source, kPackedArrayCount> sources_of(const HostStep& step) {
  return {source_of(step.vertices),      source_of(step.tets),
          source_of(step.neighbors),     source_of(step.tet_block),
          source_of(step.vertex_values), source_of(step.vertex_gradients),
          source_of(step.boundary),      source_of(step.patches),
          source_of(step.amr_values),    source_of(step.kd_nodes)};
}

// Offsets of every array and the total size, shared by packed_size and pack_step so the two
// can never disagree.
uint64_t plan_layout(const std::array<Source, kPackedArrayCount>& sources,
                     std::array<PackedArray, kPackedArrayCount>& arrays) {
  uint64_t offset = 0;
  for (int i = 0; i < kPackedArrayCount; ++i) {
    offset = align_up(offset);
    arrays[i] = {offset, sources[i].count};
    offset += sources[i].count * sources[i].element_size;
  }
  return align_up(offset);
}

template <typename T>
Span<const T> span_at(const std::byte* base, const PackedArray& array) {
  if (array.count == 0) return {};
  return {reinterpret_cast<const T*>(base + array.offset), array.count};
}

}  // namespace

uint64_t packed_size(const HostStep& step) {
  std::array<PackedArray, kPackedArrayCount> arrays{};
  return plan_layout(sources_of(step), arrays);
}

PackedStep pack_step(const HostStep& step, bool page_locked) {
  PackedStep packed;
  packed.step_index = step.step_index;
  packed.time = step.time;
  packed.field = step.field;
  packed.domain = step.domain;
  packed.value_min = step.value_min;
  packed.value_max = step.value_max;
  packed.block_count = step.block_count;
  const auto sources = sources_of(step);
  const uint64_t total = plan_layout(sources, packed.arrays);
  packed.buffer = PinnedBuffer(total, page_locked);
  for (int i = 0; i < kPackedArrayCount; ++i) {
    const uint64_t bytes = sources[i].count * sources[i].element_size;
    HV_CHECK(packed.arrays[i].offset + bytes <= total);
    if (bytes > 0)
      std::memcpy(packed.buffer.data() + packed.arrays[i].offset, sources[i].data, bytes);
  }
  return packed;
}

StepView PackedStep::view_at(const std::byte* base) const {
  auto at = [&](PackedArrayKind kind) -> const PackedArray& {
    return arrays[static_cast<int>(kind)];
  };
  StepView v;
  v.vertices = span_at<Vec3f>(base, at(PackedArrayKind::vertices));
  v.tets = span_at<Tet>(base, at(PackedArrayKind::tets));
  v.neighbors = span_at<TetNeighbors>(base, at(PackedArrayKind::neighbors));
  v.tet_block = span_at<int32_t>(base, at(PackedArrayKind::tet_block));
  v.vertex_values = span_at<float>(base, at(PackedArrayKind::vertex_values));
  v.vertex_gradients = span_at<Vec3f>(base, at(PackedArrayKind::vertex_gradients));
  v.boundary = span_at<BoundaryTriangle>(base, at(PackedArrayKind::boundary));
  v.patches = span_at<AmrPatchView>(base, at(PackedArrayKind::patches));
  v.amr_values = span_at<float>(base, at(PackedArrayKind::amr_values));
  v.kd_nodes = span_at<KdNode>(base, at(PackedArrayKind::kd_nodes));
  v.domain = domain;
  v.value_min = value_min;
  v.value_max = value_max;
  v.block_count = block_count;
  return v;
}

}  // namespace hv
