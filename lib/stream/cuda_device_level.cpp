#include "stream/cuda_device_level.h"

#ifdef HV_WITH_CUDA
#include <cuda_runtime.h>

#include "core/cuda_check.h"
#include "stream/device_step.h"
#endif

#include <string>

#include "core/error.h"

namespace hv {

#ifdef HV_WITH_CUDA
namespace {

class CudaUpload : public DeviceUpload {
 public:
  CudaUpload(const HostStep& step, cudaStream_t stream) {
    HV_CUDA_CHECK(cudaEventCreateWithFlags(&done_, cudaEventDisableTiming));
    step_ = DeviceStep::upload(step, stream);
    HV_CUDA_CHECK(cudaEventRecord(done_, stream));
  }
  ~CudaUpload() override {
    if (done_ != nullptr) cudaEventDestroy(done_);
  }
  void wait() override { HV_CUDA_CHECK(cudaEventSynchronize(done_)); }
  StepView view() const override { return step_.view(); }
  uint64_t bytes() const override { return step_.bytes(); }

 private:
  cudaEvent_t done_ = nullptr;
  DeviceStep step_;
};

class CudaDeviceLevel : public DeviceLevel {
 public:
  CudaDeviceLevel(std::string name, int device) : name_(std::move(name)), device_(device) {
    HV_CUDA_CHECK(cudaStreamCreateWithFlags(&stream_, cudaStreamNonBlocking));
  }
  ~CudaDeviceLevel() override {
    cudaStreamSynchronize(stream_);
    cudaStreamDestroy(stream_);
  }
  // Called from the cache's own thread, whose current device is not the renderer's by itself
  // (the current device is per host thread): one GPU per rank needs it set here.
  std::unique_ptr<DeviceUpload> upload(const HostStep& step) override {
    HV_CUDA_CHECK(cudaSetDevice(device_));
    return std::make_unique<CudaUpload>(step, stream_);
  }
  uint64_t free_bytes() const override {
    HV_CUDA_CHECK(cudaSetDevice(device_));
    size_t free = 0, total = 0;
    HV_CUDA_CHECK(cudaMemGetInfo(&free, &total));
    return free;
  }
  std::string name() const override { return name_; }

 private:
  std::string name_;
  int device_ = 0;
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
  return std::make_unique<CudaDeviceLevel>(properties.name, device);
}

#else

std::unique_ptr<DeviceLevel> make_cuda_device_level(std::string* why_not) {
  if (why_not != nullptr) *why_not = "this build has no CUDA backend";
  return nullptr;
}

#endif

}  // namespace hv
