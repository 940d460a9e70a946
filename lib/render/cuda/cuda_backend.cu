// The CUDA backend (render/backend.h): the kernels/ pixel passes the CPU backend runs, launched as
// CUDA grids through the same frame driver (render/frame_driver.h). It keeps one step on the
// device (a DeviceStep, or the step cache's resident L1 copy, plus the AMR in the chosen texture
// storage), uploads the per-frame tables, runs the frame and downloads the image.
#include <cuda_runtime.h>

#include <algorithm>
#include <chrono>
#include <vector>

#include "core/cuda_check.h"
#include "render/backend.h"
#include "render/cuda/cuda_amr_storage.cuh"
#include "render/cuda/cuda_launch.cuh"
#include "render/frame_driver.h"
#include "stream/device_step.h"

namespace hv {

namespace {

// A device array that grows as needed and is reused across frames.
template <typename T>
struct DeviceArray {
  T* ptr = nullptr;
  uint64_t count = 0, capacity = 0;
  const void* source = nullptr;  // host array it mirrors (for change detection)

  void reserve(uint64_t n) {
    if (n <= capacity) return;
    if (ptr != nullptr) cudaFree(ptr);
    ptr = nullptr;
    HV_CUDA_CHECK(cudaMalloc(&ptr, std::max<uint64_t>(n, 1) * sizeof(T)));
    capacity = n;
  }
  void assign(Span<const T> host, cudaStream_t stream) {
    reserve(host.size());
    count = host.size();
    source = host.data();
    if (count > 0)
      HV_CUDA_CHECK(
          cudaMemcpyAsync(ptr, host.data(), count * sizeof(T), cudaMemcpyHostToDevice, stream));
  }
  // Uploads only when the host array is another one than last time (since forget()).
  void mirror(Span<const T> host, cudaStream_t stream) {
    if (host.data() == source && host.size() == count) return;
    assign(host, stream);
  }
  // A new step's host arrays may reuse the freed ones' addresses and sizes: the next mirror
  // uploads whatever it is given.
  void forget() { source = nullptr; }
  Span<const T> span() const { return {ptr, count}; }
  ~DeviceArray() {
    if (ptr != nullptr) cudaFree(ptr);
  }
};

double elapsed_ms(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

struct CudaState {
  AmrStorage storage = AmrStorage::texture;
  MultiPassLaunch launch = MultiPassLaunch::per_pass;
  cudaStream_t stream = nullptr;
  cudaEvent_t start = nullptr, stop = nullptr;
  DeviceStep step;
  AmrTextureStorage amr;
  bool textures = false;  // the step's AMR lives in amr (texture or packed storage)
  StepView device_view;
  DeviceArray<uint64_t> patch_textures;
  DeviceArray<AtlasCorner> atlas_corners;
  DeviceArray<BvhNode> boundary_nodes, tet_nodes;
  DeviceArray<int32_t> boundary_items, tet_items, camera_tets;
  DeviceArray<uint8_t> tet_contested;
  DeviceArray<Vec4f> tf, rgba;
  DeviceArray<Vec4f> step_tables;  // uploaded when their generation changes
  uint64_t step_tables_generation = 0;
  DeviceArray<int32_t> patch_table;
  DeviceArray<int32_t> tf_breaks, tf_break_below;
  DeviceArray<float> depth;
  DeviceArray<MultiPassRay> rays;
  DeviceArray<FrameCounters> counters;
  DeviceTimes times;
};

// The frame driver's launcher on the device: every pass a 2D grid on the backend's stream.
class CudaLaunch {
 public:
  static constexpr bool kTextures = true;

  CudaLaunch(CudaState& s, int width, int height)
      : s_(s),
        width_(width),
        height_(height),
        block_(kPixelBlockX, kPixelBlockY),
        grid_((width + kPixelBlockX - 1) / kPixelBlockX,
              (height + kPixelBlockY - 1) / kPixelBlockY) {}

  PixelOutput output() { return {s_.rgba.ptr, s_.depth.ptr}; }
  MultiPassRay* rays() {
    s_.rays.reserve(uint64_t(width_) * height_);
    return s_.rays.ptr;
  }
  template <typename F>
  void each(const F& f) {
    pixel_kernel<<<grid_, block_, 0, s_.stream>>>(f, width_, height_);
    HV_CUDA_CHECK(cudaGetLastError());
  }
  template <typename F>
  void each_counted(const F& f) {
    pixel_counted_kernel<<<grid_, block_, 0, s_.stream>>>(f, width_, height_, s_.counters.ptr);
    HV_CUDA_CHECK(cudaGetLastError());
  }
  // Reads the count back: the driver's peel loop decides on it before the next launch.
  template <typename F>
  uint64_t count(const F& f) {
    HV_CUDA_CHECK(cudaMemsetAsync(&s_.counters.ptr->counted, 0, sizeof(unsigned int), s_.stream));
    pixel_count_kernel<<<grid_, block_, 0, s_.stream>>>(f, width_, height_, s_.counters.ptr);
    HV_CUDA_CHECK(cudaGetLastError());
    unsigned int counted = 0;
    HV_CUDA_CHECK(cudaMemcpyAsync(&counted, &s_.counters.ptr->counted, sizeof counted,
                                  cudaMemcpyDeviceToHost, s_.stream));
    HV_CUDA_CHECK(cudaStreamSynchronize(s_.stream));
    return counted;
  }
  void add_bound_hits(uint64_t n) { bound_hits += n; }
  void add_pass() { ++s_.times.passes; }

  uint64_t bound_hits = 0;  // found by the driver on the host

 private:
  CudaState& s_;
  int width_, height_;
  dim3 block_, grid_;
};

class CudaBackend final : public Backend {
 public:
  CudaBackend(AmrStorage storage, MultiPassLaunch launch, int device) {
    CudaState& s = s_;
    s.storage = storage;
    s.launch = launch;
    int count = 0;
    if (cudaGetDeviceCount(&count) != cudaSuccess || count == 0) {
      cudaGetLastError();
      fail(ExitCode::runtime, "--device cuda: no usable CUDA device on this machine");
    }
    if (device >= count)
      fail(ExitCode::usage, "--device cuda:{}: this process sees {} CUDA devices (0 to {})", device,
           count, count - 1);
    // The device is per host thread: this one renders; the step cache's thread sets the same
    // device for its uploads (stream/cuda_device_level.cpp).
    HV_CUDA_CHECK(cudaSetDevice(device));
    HV_CUDA_CHECK(cudaStreamCreateWithFlags(&s.stream, cudaStreamNonBlocking));
    HV_CUDA_CHECK(cudaEventCreate(&s.start));
    HV_CUDA_CHECK(cudaEventCreate(&s.stop));
    s.counters.reserve(1);
  }

  ~CudaBackend() override {
    CudaState& s = s_;
    if (s.stream) cudaStreamSynchronize(s.stream);
    s.step = DeviceStep{};  // freed on the stream before it goes
    if (s.stream) cudaStreamSynchronize(s.stream);
    if (s.start) cudaEventDestroy(s.start);
    if (s.stop) cudaEventDestroy(s.stop);
    if (s.stream) cudaStreamDestroy(s.stream);
  }

  DeviceTimes times() const override { return s_.times; }

  // Uploads the step in the chosen AMR storage. Over a `resident` copy (the step cache's L1 copy)
  // only the texture storage and its tables are uploaded: the kernels read the resident arrays.
  void set_step(const StepView& host, const StepView* resident) override {
    CudaState& s = s_;
    const auto start = std::chrono::steady_clock::now();
    s.times = DeviceTimes{};
    s.step = DeviceStep{};
    // The Renderer builds the step's hierarchies anew (set_step, then on first need).
    s.boundary_nodes.forget();
    s.boundary_items.forget();
    s.tet_nodes.forget();
    s.tet_items.forget();
    s.tet_contested.forget();
    s.textures = s.storage != AmrStorage::linear && host.has_amr();
    if (s.textures) {
      s.amr.build(host, s.storage == AmrStorage::packed, s.stream);
      s.patch_textures.assign(make_span(s.amr.patch_textures()), s.stream);
      s.atlas_corners.assign(make_span(s.amr.atlas_corners()), s.stream);
      HV_CUDA_CHECK(cudaStreamSynchronize(s.stream));
      s.times.amr_upload_ms = elapsed_ms(start);
    } else {
      s.amr.release();
    }
    StepView upload = resident != nullptr ? StepView{} : host;
    if (s.textures) upload.amr_values = {};  // the samples live in the textures
    s.step = DeviceStep::upload(upload, s.stream);
    HV_CUDA_CHECK(cudaStreamSynchronize(s.stream));
    s.device_view = resident != nullptr ? *resident : s.step.view();
    s.times.amr_bytes = s.textures ? s.amr.bytes() : host.amr_values.size_bytes();
    s.times.pack_ms = s.amr.pack_ms();
    s.times.device_bytes = s.step.bytes() + (s.textures ? s.amr.bytes() : 0);
    s.times.step_upload_ms = elapsed_ms(start);
  }

  void render(const RenderParams& host_params, Method method, FrameImage& image) override {
    CudaState& s = s_;
    const int width = host_params.camera.width, height = host_params.camera.height;
    const uint64_t pixels = uint64_t(width) * height;
    const DeviceTimes step_times = s.times;
    s.times = DeviceTimes{};
    s.times.step_upload_ms = step_times.step_upload_ms;
    s.times.amr_upload_ms = step_times.amr_upload_ms;
    s.times.pack_ms = step_times.pack_ms;
    s.times.device_bytes = step_times.device_bytes;
    s.times.amr_bytes = step_times.amr_bytes;
    const auto upload_start = std::chrono::steady_clock::now();
    RenderParams params = host_params;
    params.step = s.device_view;
    if (s.textures) {
      params.amr_textures.patch_textures = s.patch_textures.span();
      params.amr_textures.atlas_corners = s.atlas_corners.span();
      params.amr_textures.atlas = s.amr.atlas_texture();
    }
    s.tf.assign(host_params.tf.entries, s.stream);
    params.tf.entries = s.tf.span();
    s.tf_breaks.assign(host_params.tf.breaks, s.stream);
    s.tf_break_below.assign(host_params.tf.break_below, s.stream);
    params.tf.breaks = s.tf_breaks.span();
    params.tf.break_below = s.tf_break_below.span();
    if (host_params.step_tables.generation != s.step_tables_generation) {
      s.step_tables.assign(host_params.step_tables.planes, s.stream);
      s.step_tables_generation = host_params.step_tables.generation;
    }
    s.patch_table.assign(host_params.step_tables.patch_table, s.stream);
    params.step_tables.planes = s.step_tables.span();
    params.step_tables.patch_table = s.patch_table.span();
    s.boundary_nodes.mirror(host_params.boundary_bvh, s.stream);
    s.boundary_items.mirror(host_params.boundary_items, s.stream);
    s.tet_nodes.mirror(host_params.tet_bvh, s.stream);
    s.tet_items.mirror(host_params.tet_items, s.stream);
    s.tet_contested.mirror(host_params.tet_contested, s.stream);
    s.camera_tets.assign(host_params.camera_tets, s.stream);
    params.boundary_bvh = s.boundary_nodes.span();
    params.boundary_items = s.boundary_items.span();
    params.tet_bvh = s.tet_nodes.span();
    params.tet_items = s.tet_items.span();
    params.tet_contested = s.tet_contested.span();
    params.camera_tets = s.camera_tets.span();
    s.rgba.reserve(pixels);
    s.depth.reserve(pixels);
    HV_CUDA_CHECK(cudaMemsetAsync(s.counters.ptr, 0, sizeof(FrameCounters), s.stream));
    HV_CUDA_CHECK(cudaStreamSynchronize(s.stream));
    s.times.frame_upload_ms = elapsed_ms(upload_start);

    CudaLaunch launch(s, width, height);
    HV_CUDA_CHECK(cudaEventRecord(s.start, s.stream));
    run_frame(launch, params, method, s.textures ? s.storage : AmrStorage::linear, s.launch);
    HV_CUDA_CHECK(cudaEventRecord(s.stop, s.stream));
    HV_CUDA_CHECK(cudaEventSynchronize(s.stop));
    float render_ms = 0;
    HV_CUDA_CHECK(cudaEventElapsedTime(&render_ms, s.start, s.stop));
    s.times.kernel_ms = render_ms;

    const auto download_start = std::chrono::steady_clock::now();
    image.width = width;
    image.height = height;
    image.rgba.resize(pixels);
    image.depth.resize(pixels);
    FrameCounters counters{};
    HV_CUDA_CHECK(cudaMemcpyAsync(image.rgba.data(), s.rgba.ptr, pixels * sizeof(Vec4f),
                                  cudaMemcpyDeviceToHost, s.stream));
    HV_CUDA_CHECK(cudaMemcpyAsync(image.depth.data(), s.depth.ptr, pixels * sizeof(float),
                                  cudaMemcpyDeviceToHost, s.stream));
    HV_CUDA_CHECK(cudaMemcpyAsync(&counters, s.counters.ptr, sizeof counters,
                                  cudaMemcpyDeviceToHost, s.stream));
    HV_CUDA_CHECK(cudaStreamSynchronize(s.stream));
    s.times.download_ms = elapsed_ms(download_start);
    image.stats.nan_samples = counters.nan_samples;
    image.stats.steps = counters.steps;
    image.stats.bound_hits = counters.bound_hits + launch.bound_hits;
    image.stats.bound_rays = counters.bound_rays + launch.bound_hits;  // one per peel-bound ray
    image.stats.max_layers = static_cast<int32_t>(counters.max_layers);
    image.stats.rays = pixels;
  }

 private:
  CudaState s_;
};

}  // namespace

std::unique_ptr<Backend> make_cuda_backend(const DeviceOptions& options) {
  return std::make_unique<CudaBackend>(
      options.amr_storage.value_or(AmrStorage::texture),
      options.multi_pass_launch.value_or(MultiPassLaunch::per_pass),
      options.cuda_device.value_or(0));
}

}  // namespace hv
