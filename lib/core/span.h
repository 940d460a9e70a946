// A non-owning view of contiguous memory, usable on host and device (std::span is not
// guaranteed to be callable from device code). Owners live outside kernels/.
#pragma once

#include <cstdint>

#include "core/hostdev.h"

namespace hv {

template <typename T>
struct Span {
  T* ptr = nullptr;
  uint64_t count = 0;

  constexpr Span() = default;
  HV_HOST_DEVICE constexpr Span(T* p, uint64_t n) : ptr(p), count(n) {}
  // Span<const T> from Span<T>.
  template <typename U>
  HV_HOST_DEVICE constexpr Span(const Span<U>& o) : ptr(o.ptr), count(o.count) {}

  HV_HOST_DEVICE constexpr T& operator[](uint64_t i) const { return ptr[i]; }
  HV_HOST_DEVICE constexpr uint64_t size() const { return count; }
  HV_HOST_DEVICE constexpr bool empty() const { return count == 0; }
  HV_HOST_DEVICE constexpr T* data() const { return ptr; }
  HV_HOST_DEVICE constexpr T* begin() const { return ptr; }
  HV_HOST_DEVICE constexpr T* end() const { return ptr + count; }
  HV_HOST_DEVICE constexpr uint64_t size_bytes() const { return count * sizeof(T); }
};

// Host-side convenience: a span over any contiguous container (std::vector, std::array).
template <typename Container>
auto make_span(Container& c) -> Span<typename Container::value_type> {
  return {c.data(), static_cast<uint64_t>(c.size())};
}
template <typename Container>
auto make_span(const Container& c) -> Span<const typename Container::value_type> {
  return {c.data(), static_cast<uint64_t>(c.size())};
}

}  // namespace hv
