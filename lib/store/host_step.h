// A preprocessed time step in host memory, in the two forms hv needs:
//
//  - HostStep, the owner of a step on its way to the renderer: one aligned buffer (page-locked
//    when a GPU is in use) holding every array of HV_STEP_ARRAYS at a recorded offset. The store
//    reader fills it in place, the cache holds it as it is (L2), the GPU level copies the buffer
//    whole and rebases the same offsets on the device (stream/device_step.h), as NanoVDB does
//    with its one buffer valid on disk, host and device.
//  - StepArrays, a step built in code (tests, fixtures, benchmarks): one std::vector per array,
//    convenient to fill; pack() makes a HostStep of it.
//
// Both are generated from the one list in kernels/step_view.h; view() is the StepView the ray
// code reads. Layout of a HostStep: the arrays in list order, each starting on a
// kPinnedAlignment boundary (an empty array has count 0 and the offset of the next one).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/math.h"
#include "kernels/step_view.h"
#include "store/pinned_buffer.h"

namespace hv {

// Which time step a step is and which variable its values hold.
struct StepIdentity {
  int64_t step_index = 0;
  double time = 0.0;
  std::string field;
};

struct StepArrays : StepIdentity, StepScalars {
#define HV_STEP_VECTOR(name, type) std::vector<type> name;
  HV_STEP_ARRAYS(HV_STEP_VECTOR)
#undef HV_STEP_VECTOR

  StepView view() const;
  uint64_t bytes() const;  // of the arrays' elements
};

// Writable spans over a HostStep's arrays (what a reader fills).
struct MutableStepView {
#define HV_STEP_MUTABLE_SPAN(name, type) Span<type> name;
  HV_STEP_ARRAYS(HV_STEP_MUTABLE_SPAN)
#undef HV_STEP_MUTABLE_SPAN
};

// Element counts per array, in list order.
using StepCounts = std::array<uint64_t, kStepArrayCount>;
StepCounts counts_of(const StepView& step);

// Where each array of a step lies in its buffer: byte offsets, counts and the total size.
struct StepLayout {
  struct Array {
    uint64_t offset = 0;  // bytes from the start of the buffer
    uint64_t count = 0;   // elements
  };
  std::array<Array, kStepArrayCount> arrays{};
  uint64_t bytes = 0;  // the whole buffer, a multiple of kPinnedAlignment

  static StepLayout plan(const StepCounts& counts);
  // The arrays of a buffer with this layout at `base` (host or device memory).
  StepView view_at(const std::byte* base) const;
  MutableStepView mutable_at(std::byte* base) const;
};

class HostStep : public StepIdentity, public StepScalars {
 public:
  HostStep() = default;
  HostStep(HostStep&&) noexcept = default;
  HostStep& operator=(HostStep&&) noexcept = default;
  HostStep(const HostStep&) = delete;
  HostStep& operator=(const HostStep&) = delete;

  // A buffer for `counts` elements per array, uninitialized (page-locked when asked and the
  // build can). Throws Error(runtime) when out of memory.
  static HostStep allocate(const StepCounts& counts, bool page_locked);
  // A copy of `step`'s arrays and scalars (identity left default).
  static HostStep pack(const StepView& step, bool page_locked);

  StepView view() const;
  MutableStepView arrays() { return layout_.mutable_at(buffer_.data()); }
  const StepLayout& layout() const { return layout_; }
  const PinnedBuffer& buffer() const { return buffer_; }
  uint64_t bytes() const { return layout_.bytes; }  // what a cache level accounts for it

 private:
  StepLayout layout_;
  PinnedBuffer buffer_;
};

// The bricks of empty-space skipping (kernels/amr_sample.h, amr_brick_at) of these patches over
// their samples: per patch its first brick, per brick the range of its samples (lo = -inf,
// hi = +inf where one is not finite). Every reader and builder of a step with AMR fills them.
struct AmrBricks {
  std::vector<uint32_t> starts;
  std::vector<AmrRange> ranges;
};
AmrBricks make_amr_bricks(Span<const AmrPatchView> patches, Span<const float> values);
// Fills step.brick_starts and step.brick_ranges from its patches and samples.
void fill_amr_bricks(StepArrays& step);

// The packed copy of a step built in code, its identity and scalars included, and back.
HostStep pack(const StepArrays& step, bool page_locked = false);
StepArrays unpack(const HostStep& step);

}  // namespace hv
