// PackedStep: one time step as a single aligned buffer in (pinned) host memory, the form the
// L2 cache holds. Every array of the step lies at a recorded offset in one allocation, so the
// GPU level uploads it with one asynchronous copy and rebases the same offsets onto the device
// pointer (view_at), as NanoVDB does with its one buffer valid on host and device.
//
// Layout: the arrays of StepView in declaration order (vertices, tets, neighbours, tet_block,
// vertex_values, vertex_gradients, boundary, patches, amr_values, kd_nodes), each starting on a
// kPinnedAlignment boundary; `arrays` records each one's byte offset and element count. An
// empty array has count 0 and its offset is that of the next one.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "store/host_step.h"
#include "kernels/step_view.h"
#include "stream/pinned_memory.h"

namespace hv {

struct PackedArray {
  uint64_t offset = 0;  // bytes from the start of the buffer
  uint64_t count = 0;   // elements
};

// Index of each array in PackedStep::arrays.
enum class PackedArrayKind : int {
  vertices,
  tets,
  neighbors,
  tet_block,
  vertex_values,
  vertex_gradients,
  boundary,
  patches,
  amr_values,
  kd_nodes,
};
inline constexpr int kPackedArrayCount = 10;

struct PackedStep {
  int64_t step_index = 0;
  double time = 0.0;
  std::string field;
  PinnedBuffer buffer;
  std::array<PackedArray, kPackedArrayCount> arrays{};
  // Scalars of StepView that are not arrays.
  Box3f domain;
  float value_min = 0.0f;
  float value_max = 0.0f;
  int32_t block_count = 0;

  // Bytes the cache level accounts for this step (the whole buffer).
  uint64_t bytes() const { return buffer.size(); }

  // The step with every span pointing into `base`, a copy of `buffer` anywhere (host or
  // device). view() is the host view over `buffer` itself.
  StepView view_at(const std::byte* base) const;
  StepView view() const { return view_at(buffer.data()); }
};

// Bytes a packed copy of `step` takes (alignment padding included).
uint64_t packed_size(const HostStep& step);

// Copies `step` into one new buffer (page-locked when `page_locked` and the build allows).
PackedStep pack_step(const HostStep& step, bool page_locked);

}  // namespace hv
