// The host memory of a step (HostStep's buffer). With the CUDA backend in use the buffers are
// page-locked (cudaHostAlloc), so the copy stream can move them to the device asynchronously at
// full bus speed; otherwise they are plain aligned allocations.
#pragma once

#include <cstddef>
#include <cstdint>

namespace hv {

// Every array of a HostStep starts on this boundary: enough for any vector load on the host
// and for coalesced device reads; the store's sections are 4 KiB aligned, a multiple of it.
inline constexpr uint64_t kPinnedAlignment = 256;

// One owned allocation. Move-only; the memory is released in the same way it was taken.
class PinnedBuffer {
 public:
  PinnedBuffer() = default;
  // `page_locked` asks for cudaHostAlloc; in a build without CUDA it falls back to aligned
  // memory (page_locked() then reports false). Throws hv::Error(runtime) when out of memory.
  PinnedBuffer(uint64_t bytes, bool page_locked);
  ~PinnedBuffer();
  PinnedBuffer(PinnedBuffer&& other) noexcept;
  PinnedBuffer& operator=(PinnedBuffer&& other) noexcept;
  PinnedBuffer(const PinnedBuffer&) = delete;
  PinnedBuffer& operator=(const PinnedBuffer&) = delete;

  std::byte* data() const { return data_; }
  uint64_t size() const { return size_; }
  bool page_locked() const { return page_locked_; }

 private:
  void release();

  std::byte* data_ = nullptr;
  uint64_t size_ = 0;
  bool page_locked_ = false;
};

// True when this build can page-lock memory (compiled with the CUDA runtime).
bool can_page_lock();

}  // namespace hv
