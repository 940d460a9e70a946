#include "stream/cuda_device_level.h"

#ifdef HV_WITH_CUDA
#include <cuda_runtime.h>

#include "core/cuda_check.h"
#endif

#include <string>

#include "core/error.h"

namespace hv {

#ifdef HV_WITH_CUDA
namespace {

class CudaUpload : public DeviceUpload {
 public:
  CudaUpload(const PackedStep& step, cudaStream_t stream) : stream_(stream), bytes_(step.bytes()) {
    HV_CUDA_CHECK(cudaEventCreateWithFlags(&done_, cudaEventDisableTiming));
    if (bytes_ > 0) {
      HV_CUDA_CHECK(cudaMallocAsync(&base_, bytes_, stream_));
      HV_CUDA_CHECK(
          cudaMemcpyAsync(base_, step.buffer.data(), bytes_, cudaMemcpyHostToDevice, stream_));
    }
    HV_CUDA_CHECK(cudaEventRecord(done_, stream_));
    view_ = step.view_at(static_cast<const std::byte*>(base_));
  }
  ~CudaUpload() override {
    if (base_ != nullptr) cudaFreeAsync(base_, stream_);
    if (done_ != nullptr) cudaEventDestroy(done_);
  }
  void wait() override { HV_CUDA_CHECK(cudaEventSynchronize(done_)); }
  StepView view() const override { return view_; }
  uint64_t bytes() const override { return bytes_; }

 private:
  cudaStream_t stream_;
  cudaEvent_t done_ = nullptr;
  void* base_ = nullptr;
  uint64_t bytes_;
  StepView view_;
};

class CudaDeviceLevel : public DeviceLevel {
 public:
  explicit CudaDeviceLevel(std::string name) : name_(std::move(name)) {
    HV_CUDA_CHECK(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
  }
  ~CudaDeviceLevel() override {
    cudaStreamSynchronize(stream_);
    cudaStreamDestroy(stream_);
  }
  std::unique_ptr<DeviceUpload> upload(const PackedStep& step) override {
    return std::make_unique<CudaUpload>(step, stream_);
  }
  uint64_t free_bytes() const override {
    size_t free = 0, total = 0;
    HV_CUDA_CHECK(cudaMemGetInfo(&free, &total));
    return free;
  }
  std::string name() const override { return name_; }

 private:
  std::string name_;
  cudaStream_t stream_ = nullptr;
};

}  // namespace

std::unique_ptr<DeviceLevel> make_cuda_device_level(std::string* why_not) {
  int device = 0;
  cudaError_t status = cudaGetDevice(&device);
  cudaDeviceProp properties{};
  if (status == cudaSuccess) status = cudaGetDeviceProperties(&properties, device);
  if (status != cudaSuccess) {
    if (why_not != nullptr)
      *why_not = std::string("no usable CUDA device: ") + cudaGetErrorString(status);
    cudaGetLastError();
    return nullptr;
  }
  return std::make_unique<CudaDeviceLevel>(properties.name);
}

#else

std::unique_ptr<DeviceLevel> make_cuda_device_level(std::string* why_not) {
  if (why_not != nullptr) *why_not = "this build has no CUDA backend";
  return nullptr;
}

#endif

}  // namespace hv
