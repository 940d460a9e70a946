// The CUDA backend (lib/render/cuda/cuda_backend.h): the same per-pixel functions as the CPU
// backend (kernels/single_pass.h, multi_pass.h, reference.h), launched over 16x8-pixel blocks.
#include <cuda_runtime.h>

#include <algorithm>
#include <chrono>
#include <cstring>

#include "render/cuda/cuda_amr_storage.cuh"
#include "kernels/multi_pass.h"
#include "kernels/reference.h"
#include "kernels/single_pass.h"
#include "render/cuda/cuda_backend.h"
#include "core/cuda_check.h"
#include "stream/device_step.h"

namespace hv {

AmrStorageChoice parse_amr_storage(const std::string& text) {
  if (text == "linear") return AmrStorageChoice::linear;
  if (text == "texture") return AmrStorageChoice::texture;
  if (text == "packed") return AmrStorageChoice::packed;
  fail(ExitCode::usage, "--amr-storage: expected linear, texture or packed, got '{}'", text);
}

const char* amr_storage_name(AmrStorageChoice storage) {
  switch (storage) {
    case AmrStorageChoice::linear:
      return "linear";
    case AmrStorageChoice::texture:
      return "texture";
    case AmrStorageChoice::packed:
      return "packed";
  }
  return "?";
}

MultiPassLaunch parse_multi_pass_launch(const std::string& text) {
  if (text == "per-pass") return MultiPassLaunch::per_pass;
  if (text == "one-kernel") return MultiPassLaunch::one_kernel;
  fail(ExitCode::usage, "--multi-pass-launch: expected per-pass or one-kernel, got '{}'", text);
}

const char* multi_pass_launch_name(MultiPassLaunch launch) {
  return launch == MultiPassLaunch::per_pass ? "per-pass" : "one-kernel";
}

namespace {

constexpr int kBlockX = 16, kBlockY = 8;

// Counters the kernels add to once per block (the device status of a frame).
struct FrameCounters {
  unsigned long long nan_samples;
  unsigned long long steps;
  unsigned long long bound_hits;
  unsigned int max_layers;
  unsigned int peeled;  // multi-pass per-pass: rays that peeled a layer in this pass
};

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
  // Uploads only when the host array is another one than last time.
  void mirror(Span<const T> host, cudaStream_t stream) {
    if (host.data() == source && host.size() == count) return;
    assign(host, stream);
  }
  Span<const T> span() const { return {ptr, count}; }
  ~DeviceArray() {
    if (ptr != nullptr) cudaFree(ptr);
  }
};

__device__ void add_counters(FrameCounters* counters, const PixelStats& st) {
  __shared__ unsigned long long s_nan, s_steps, s_bounds;
  __shared__ unsigned int s_layers;
  const bool first = threadIdx.x == 0 && threadIdx.y == 0;
  if (first) {
    s_nan = 0;
    s_steps = 0;
    s_bounds = 0;
    s_layers = 0;
  }
  __syncthreads();
  if (st.nan_samples) atomicAdd(&s_nan, static_cast<unsigned long long>(st.nan_samples));
  if (st.steps) atomicAdd(&s_steps, static_cast<unsigned long long>(st.steps));
  if (st.bound_hits) atomicAdd(&s_bounds, static_cast<unsigned long long>(st.bound_hits));
  if (st.layers) atomicMax(&s_layers, st.layers);
  __syncthreads();
  if (first) {
    if (s_nan) atomicAdd(&counters->nan_samples, s_nan);
    if (s_steps) atomicAdd(&counters->steps, s_steps);
    if (s_bounds) atomicAdd(&counters->bound_hits, s_bounds);
    if (s_layers) atomicMax(&counters->max_layers, s_layers);
  }
}

template <int kMethod>
__global__ void pixel_kernel(const RenderParams params, Vec4f* rgba, float* depth,
                             FrameCounters* counters) {
  const int px = blockIdx.x * blockDim.x + threadIdx.x;
  const int py = blockIdx.y * blockDim.y + threadIdx.y;
  PixelStats st;
  if (px < params.camera.width && py < params.camera.height) {
    const int64_t i = int64_t(py) * params.camera.width + px;
    if (kMethod == 0) single_pass_pixel(params, px, py, rgba[i], depth[i], st);
    if (kMethod == 1) multi_pass_pixel(params, px, py, rgba[i], depth[i], st);
    if (kMethod == 2) reference_pixel(params, px, py, rgba[i], depth[i], st);
  }
  add_counters(counters, st);
}

__global__ void multi_begin_kernel(const RenderParams params, MultiPassRay* rays) {
  const int px = blockIdx.x * blockDim.x + threadIdx.x;
  const int py = blockIdx.y * blockDim.y + threadIdx.y;
  if (px >= params.camera.width || py >= params.camera.height) return;
  multi_pass_begin(params, px, py, rays[int64_t(py) * params.camera.width + px]);
}

__global__ void multi_peel_kernel(const RenderParams params, MultiPassRay* rays,
                                  FrameCounters* counters) {
  const int px = blockIdx.x * blockDim.x + threadIdx.x;
  const int py = blockIdx.y * blockDim.y + threadIdx.y;
  if (px >= params.camera.width || py >= params.camera.height) return;
  if (multi_pass_peel(params, px, py, rays[int64_t(py) * params.camera.width + px])) {
    atomicAdd(&counters->peeled, 1u);
  }
}

__global__ void multi_end_kernel(const RenderParams params, MultiPassRay* rays, Vec4f* rgba,
                                 float* depth, FrameCounters* counters) {
  const int px = blockIdx.x * blockDim.x + threadIdx.x;
  const int py = blockIdx.y * blockDim.y + threadIdx.y;
  PixelStats st;
  if (px < params.camera.width && py < params.camera.height) {
    const int64_t i = int64_t(py) * params.camera.width + px;
    MultiPassRay& ray = rays[i];
    multi_pass_end(params, px, py, ray, rgba[i], depth[i]);
    st = ray.stats;
  }
  add_counters(counters, st);
}

double elapsed_ms(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

}  // namespace

struct CudaBackend::State {
  AmrStorageChoice storage = AmrStorageChoice::linear;
  MultiPassLaunch launch = MultiPassLaunch::per_pass;
  cudaStream_t stream = nullptr;
  cudaEvent_t start = nullptr, stop = nullptr;
  DeviceStep step;
  AmrTextureStorage amr;
  StepView device_view;
  const void* host_step_key = nullptr;  // the host step the device copy came from
  DeviceArray<BvhNode> boundary_nodes, tet_nodes;
  DeviceArray<int32_t> boundary_items, tet_items, camera_tets;
  DeviceArray<Vec4f> tf, rgba;
  DeviceArray<float> depth;
  DeviceArray<MultiPassRay> rays;
  DeviceArray<FrameCounters> counters;
  CudaStepStats step_stats;
  CudaFrameTimes frame_times;
};

CudaBackend::CudaBackend(AmrStorageChoice storage, MultiPassLaunch launch)
    : state_(std::make_unique<State>()) {
  State& s = *state_;
  s.storage = storage;
  s.launch = launch;
  int count = 0;
  if (cudaGetDeviceCount(&count) != cudaSuccess || count == 0) {
    cudaGetLastError();
    fail(ExitCode::runtime, "--device cuda: no usable CUDA device on this machine");
  }
  HV_CUDA_CHECK(cudaStreamCreateWithFlags(&s.stream, cudaStreamNonBlocking));
  HV_CUDA_CHECK(cudaEventCreate(&s.start));
  HV_CUDA_CHECK(cudaEventCreate(&s.stop));
  s.counters.reserve(1);
}

CudaBackend::~CudaBackend() {
  if (!state_) return;
  State& s = *state_;
  if (s.stream) cudaStreamSynchronize(s.stream);
  if (s.start) cudaEventDestroy(s.start);
  if (s.stop) cudaEventDestroy(s.stop);
  if (s.stream) cudaStreamDestroy(s.stream);
}

const CudaStepStats& CudaBackend::step_stats() const {
  return state_->step_stats;
}
const CudaFrameTimes& CudaBackend::frame_times() const {
  return state_->frame_times;
}

void CudaBackend::set_step(const StepView& host_step, const StepView* resident) {
  State& s = *state_;
  const auto start = std::chrono::steady_clock::now();
  s.step_stats = CudaStepStats{};
  s.step = DeviceStep{};
  const bool textures = s.storage != AmrStorageChoice::linear && host_step.has_amr();
  StepView upload_view = resident != nullptr ? StepView{} : host_step;
  std::vector<AmrPatchView> table;
  if (textures) {
    table = s.amr.build(host_step, s.storage == AmrStorageChoice::packed, s.stream);
    HV_CUDA_CHECK(cudaStreamSynchronize(s.stream));
    s.step_stats.amr_upload_ms = elapsed_ms(start);
    upload_view.patches = make_span(table);
    upload_view.amr_values = {};  // the samples live in textures
  } else {
    s.amr.release();
  }
  // Either the whole step, or (over a resident copy) only the patch table of the textures.
  s.step = DeviceStep::upload(upload_view, s.stream);
  HV_CUDA_CHECK(cudaStreamSynchronize(s.stream));
  s.device_view = resident != nullptr ? *resident : s.step.view();
  if (textures) {
    s.device_view.patches = s.step.view().patches;
    s.device_view.amr_values = {};
    s.device_view.amr_storage =
        s.storage == AmrStorageChoice::packed ? kAmrPackedAtlas : kAmrTextureObjects;
    s.device_view.amr_atlas = s.amr.atlas_texture();
    s.step_stats.amr_bytes = s.amr.bytes();
  } else {
    s.step_stats.amr_bytes = host_step.amr_values.size_bytes();
  }
  s.host_step_key = host_step.vertices.data() != nullptr
                        ? static_cast<const void*>(host_step.vertices.data())
                        : static_cast<const void*>(host_step.patches.data());
  s.step_stats.pack_ms = s.amr.pack_ms();
  s.step_stats.device_bytes = s.step.bytes() + (textures ? s.amr.bytes() : 0);
  s.step_stats.upload_ms = elapsed_ms(start);
}

void CudaBackend::render(const RenderParams& host_params, Method method, FrameImage& image) {
  State& s = *state_;
  const int width = host_params.camera.width, height = host_params.camera.height;
  const uint64_t pixels = uint64_t(width) * height;
  s.frame_times = CudaFrameTimes{};
  const auto upload_start = std::chrono::steady_clock::now();
  RenderParams params = host_params;
  params.step = s.device_view;
  s.tf.assign(host_params.tf.entries, s.stream);
  params.tf.entries = s.tf.span();
  s.boundary_nodes.mirror(host_params.boundary_bvh, s.stream);
  s.boundary_items.mirror(host_params.boundary_items, s.stream);
  s.tet_nodes.mirror(host_params.tet_bvh, s.stream);
  s.tet_items.mirror(host_params.tet_items, s.stream);
  s.camera_tets.assign(host_params.camera_tets, s.stream);
  params.boundary_bvh = s.boundary_nodes.span();
  params.boundary_items = s.boundary_items.span();
  params.tet_bvh = s.tet_nodes.span();
  params.tet_items = s.tet_items.span();
  params.camera_tets = s.camera_tets.span();
  s.rgba.reserve(pixels);
  s.depth.reserve(pixels);
  HV_CUDA_CHECK(cudaMemsetAsync(s.counters.ptr, 0, sizeof(FrameCounters), s.stream));
  HV_CUDA_CHECK(cudaStreamSynchronize(s.stream));
  s.frame_times.upload_ms = elapsed_ms(upload_start);

  const dim3 block(kBlockX, kBlockY);
  const dim3 grid((width + kBlockX - 1) / kBlockX, (height + kBlockY - 1) / kBlockY);
  HV_CUDA_CHECK(cudaEventRecord(s.start, s.stream));
  if (method == Method::single_pass) {
    pixel_kernel<0><<<grid, block, 0, s.stream>>>(params, s.rgba.ptr, s.depth.ptr, s.counters.ptr);
  } else if (method == Method::reference) {
    pixel_kernel<2><<<grid, block, 0, s.stream>>>(params, s.rgba.ptr, s.depth.ptr, s.counters.ptr);
  } else if (s.launch == MultiPassLaunch::one_kernel) {
    pixel_kernel<1><<<grid, block, 0, s.stream>>>(params, s.rgba.ptr, s.depth.ptr, s.counters.ptr);
  } else {
    s.rays.reserve(pixels);
    multi_begin_kernel<<<grid, block, 0, s.stream>>>(params, s.rays.ptr);
    HV_CUDA_CHECK(cudaGetLastError());
    // One launch per layer until no ray peels one (the paper's loop); the count of rays that
    // peeled is read back after each pass.
    for (int32_t pass = 0; pass < params.max_walk_steps; ++pass) {
      HV_CUDA_CHECK(cudaMemsetAsync(&s.counters.ptr->peeled, 0, sizeof(unsigned int), s.stream));
      multi_peel_kernel<<<grid, block, 0, s.stream>>>(params, s.rays.ptr, s.counters.ptr);
      HV_CUDA_CHECK(cudaGetLastError());
      unsigned int peeled = 0;
      HV_CUDA_CHECK(cudaMemcpyAsync(&peeled, &s.counters.ptr->peeled, sizeof peeled,
                                    cudaMemcpyDeviceToHost, s.stream));
      HV_CUDA_CHECK(cudaStreamSynchronize(s.stream));
      ++s.frame_times.passes;
      if (peeled == 0) break;
    }
    multi_end_kernel<<<grid, block, 0, s.stream>>>(params, s.rays.ptr, s.rgba.ptr, s.depth.ptr,
                                                   s.counters.ptr);
  }
  HV_CUDA_CHECK(cudaGetLastError());
  HV_CUDA_CHECK(cudaEventRecord(s.stop, s.stream));
  HV_CUDA_CHECK(cudaEventSynchronize(s.stop));
  float render_ms = 0;
  HV_CUDA_CHECK(cudaEventElapsedTime(&render_ms, s.start, s.stop));
  s.frame_times.render_ms = render_ms;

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
  HV_CUDA_CHECK(cudaMemcpyAsync(&counters, s.counters.ptr, sizeof counters, cudaMemcpyDeviceToHost,
                                s.stream));
  HV_CUDA_CHECK(cudaStreamSynchronize(s.stream));
  s.frame_times.download_ms = elapsed_ms(download_start);
  image.stats.nan_samples = counters.nan_samples;
  image.stats.steps = counters.steps;
  image.stats.bound_hits = counters.bound_hits;
  image.stats.max_layers = static_cast<int32_t>(counters.max_layers);
  image.stats.rays = pixels;
}

}  // namespace hv
