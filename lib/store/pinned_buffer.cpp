#include "store/pinned_buffer.h"

#include <cstdlib>
#include <new>
#include <string>
#include <utility>

#ifdef HV_WITH_CUDA
#include <cuda_runtime.h>
#endif

#include "core/error.h"
#include "core/parse.h"

namespace hv {

PinnedBuffer::PinnedBuffer(uint64_t bytes, bool page_locked) : size_(bytes) {
  if (bytes == 0) return;
#ifdef HV_WITH_CUDA
  if (page_locked) {
    void* ptr = nullptr;
    const cudaError_t status = cudaHostAlloc(&ptr, bytes, cudaHostAllocDefault);
    if (status == cudaSuccess) {
      data_ = static_cast<std::byte*>(ptr);
      page_locked_ = true;
      return;
    }
    // No usable device (or pinning refused): plain memory still works, only slower to copy.
    cudaGetLastError();
  }
#else
  (void)page_locked;
#endif
  const uint64_t rounded = (bytes + kPinnedAlignment - 1) / kPinnedAlignment * kPinnedAlignment;
  data_ = static_cast<std::byte*>(std::aligned_alloc(kPinnedAlignment, rounded));
  if (data_ == nullptr) {
    size_ = 0;
    fail(ExitCode::runtime, "out of host memory allocating {} for a step", format_bytes(bytes));
  }
}

PinnedBuffer::~PinnedBuffer() {
  release();
}

PinnedBuffer::PinnedBuffer(PinnedBuffer&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)),
      size_(std::exchange(other.size_, 0)),
      page_locked_(std::exchange(other.page_locked_, false)) {}

PinnedBuffer& PinnedBuffer::operator=(PinnedBuffer&& other) noexcept {
  if (this != &other) {
    release();
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
    page_locked_ = std::exchange(other.page_locked_, false);
  }
  return *this;
}

void PinnedBuffer::release() {
  if (data_ == nullptr) return;
#ifdef HV_WITH_CUDA
  if (page_locked_) {
    cudaFreeHost(data_);
    data_ = nullptr;
    return;
  }
#endif
  std::free(data_);
  data_ = nullptr;
}

bool can_page_lock() {
#ifdef HV_WITH_CUDA
  return true;
#else
  return false;
#endif
}

}  // namespace hv
