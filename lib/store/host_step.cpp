#include "store/host_step.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>

#include "core/error.h"

namespace hv {
namespace {

uint64_t align_up(uint64_t value) {
  return (value + kPinnedAlignment - 1) / kPinnedAlignment * kPinnedAlignment;
}

// sizeof the element of each array, in list order.
constexpr std::array<uint64_t, kStepArrayCount> kElementSizes = {
#define HV_STEP_ELEMENT_SIZE(name, type) sizeof(type),
    HV_STEP_ARRAYS(HV_STEP_ELEMENT_SIZE)
#undef HV_STEP_ELEMENT_SIZE
};

// The element type of a Span type, const included.
template <typename SpanType>
using ElementOf = std::remove_pointer_t<decltype(SpanType::ptr)>;

}  // namespace

StepCounts counts_of(const StepView& step) {
  StepCounts counts{};
  for_each_step_array(step, [&](int i, const auto& span) { counts[i] = span.size(); });
  return counts;
}

StepView StepArrays::view() const {
  StepView v;
  static_cast<StepScalars&>(v) = *this;
#define HV_STEP_VIEW_OF(name, type) v.name = make_span(name);
  HV_STEP_ARRAYS(HV_STEP_VIEW_OF)
#undef HV_STEP_VIEW_OF
  return v;
}

uint64_t StepArrays::bytes() const {
  uint64_t total = 0;
  for_each_step_array(
      *this, [&](int i, const auto& values) { total += values.size() * kElementSizes[i]; });
  return total;
}

StepLayout StepLayout::plan(const StepCounts& counts) {
  StepLayout layout;
  uint64_t offset = 0;
  for (int i = 0; i < kStepArrayCount; ++i) {
    offset = align_up(offset);
    layout.arrays[i] = {offset, counts[i]};
    offset += counts[i] * kElementSizes[i];
  }
  layout.bytes = align_up(offset);
  return layout;
}

StepView StepLayout::view_at(const std::byte* base) const {
  StepView v;
  for_each_step_array(v, [&](int i, auto& span) {
    using Span = std::remove_reference_t<decltype(span)>;
    const Array& a = arrays[i];
    span = a.count == 0 ? Span()
                        : Span(reinterpret_cast<const ElementOf<Span>*>(base + a.offset), a.count);
  });
  return v;
}

MutableStepView StepLayout::mutable_at(std::byte* base) const {
  MutableStepView v;
  for_each_step_array(v, [&](int i, auto& span) {
    using Span = std::remove_reference_t<decltype(span)>;
    const Array& a = arrays[i];
    span =
        a.count == 0 ? Span() : Span(reinterpret_cast<ElementOf<Span>*>(base + a.offset), a.count);
  });
  return v;
}

HostStep HostStep::allocate(const StepCounts& counts, bool page_locked) {
  HostStep step;
  step.layout_ = StepLayout::plan(counts);
  step.buffer_ = PinnedBuffer(step.layout_.bytes, page_locked);
  return step;
}

HostStep HostStep::pack(const StepView& view, bool page_locked) {
  HostStep step = allocate(counts_of(view), page_locked);
  static_cast<StepScalars&>(step) = view;
  for_each_step_array(view, [&](int i, const auto& span) {
    if (span.empty()) return;
    std::memcpy(step.buffer_.data() + step.layout_.arrays[i].offset, span.data(),
                span.size_bytes());
  });
  return step;
}

StepView HostStep::view() const {
  StepView v = layout_.view_at(buffer_.data());
  static_cast<StepScalars&>(v) = *this;
  return v;
}

HostStep pack(const StepArrays& arrays, bool page_locked) {
  HostStep step = HostStep::pack(arrays.view(), page_locked);
  static_cast<StepIdentity&>(step) = arrays;
  return step;
}

StepArrays unpack(const HostStep& step) {
  StepArrays arrays;
  static_cast<StepIdentity&>(arrays) = step;
  static_cast<StepScalars&>(arrays) = step;
  const StepView view = step.view();
#define HV_STEP_UNPACK(name, type) arrays.name.assign(view.name.begin(), view.name.end());
  HV_STEP_ARRAYS(HV_STEP_UNPACK)
#undef HV_STEP_UNPACK
  return arrays;
}

AmrBricks make_amr_bricks(Span<const AmrPatchView> patches, Span<const float> values) {
  AmrBricks out;
  out.starts.reserve(patches.size());
  for (const AmrPatchView& patch : patches) {
    HV_CHECK_MSG(out.ranges.size() <= UINT32_MAX, "{} AMR bricks do not fit 32-bit starts",
                 out.ranges.size());
    out.starts.push_back(static_cast<uint32_t>(out.ranges.size()));
    int32_t along[3];
    for (int axis = 0; axis < 3; ++axis) along[axis] = amr_bricks_along(patch.dims[axis]);
    const uint64_t first = out.ranges.size();
    out.ranges.resize(first + uint64_t(along[0]) * along[1] * along[2],
                      AmrRange{INFINITY, -INFINITY});
    const uint64_t nx = uint64_t(patch.dims[0]), ny = uint64_t(patch.dims[1]);
    HV_CHECK(patch.sample_offset + nx * ny * uint64_t(patch.dims[2]) <= values.size());
    // A sample on a brick's side belongs to both bricks (the trilinear cells on either side
    // blend it): each sample goes into every brick whose closed sample range holds it.
    for (int32_t k = 0; k < patch.dims[2]; ++k) {
      for (int32_t j = 0; j < patch.dims[1]; ++j) {
        const float* row = values.data() + patch.sample_offset + nx * (uint64_t(j) + ny * k);
        for (int32_t i = 0; i < patch.dims[0]; ++i) {
          const float v = row[i];
          const bool finite = std::isfinite(v);
          const int32_t idx[3] = {i, j, k};
          int32_t lo[3], hi[3];
          for (int axis = 0; axis < 3; ++axis) {
            // Brick b holds samples b*B .. (b+1)*B (the last brick: up to the grid's end).
            const int32_t last = along[axis] - 1;
            hi[axis] = std::min(idx[axis] / kAmrBrickCells, last);
            lo[axis] = idx[axis] % kAmrBrickCells == 0 && idx[axis] > 0
                           ? std::min(idx[axis] / kAmrBrickCells - 1, last)
                           : hi[axis];
          }
          for (int32_t bz = lo[2]; bz <= hi[2]; ++bz)
            for (int32_t by = lo[1]; by <= hi[1]; ++by)
              for (int32_t bx = lo[0]; bx <= hi[0]; ++bx) {
                AmrRange& r =
                    out.ranges[first + bx + uint64_t(along[0]) * (by + uint64_t(along[1]) * bz)];
                if (finite) {
                  r.lo = std::min(r.lo, v);
                  r.hi = std::max(r.hi, v);
                } else {
                  r.lo = -INFINITY;
                  r.hi = INFINITY;
                }
              }
        }
      }
    }
  }
  return out;
}

void fill_amr_bricks(StepArrays& step) {
  AmrBricks bricks = make_amr_bricks(make_span(step.patches), make_span(step.amr_values));
  step.brick_starts = std::move(bricks.starts);
  step.brick_ranges = std::move(bricks.ranges);
}

}  // namespace hv
