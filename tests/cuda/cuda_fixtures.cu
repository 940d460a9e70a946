// Test-only GPU launches of shared kernels/ functions, compared with the CPU in test_cuda_*.cpp.
#include "cuda_fixtures.h"

#include "core/cuda_check.h"
#include "kernels/camera.h"
#include "render/cuda/cuda_launch.cuh"
#include "stream/device_step.h"

namespace hv::test {

std::vector<RayClip> gpu_camera_rays(const CameraView& camera, const Box3f& box) {
  const int64_t count = int64_t(camera.width) * camera.height;
  RayClip* device = nullptr;
  HV_CUDA_CHECK(cudaMalloc(&device, count * sizeof(RayClip)));
  cuda_parallel_for(count, [=] __device__(int64_t i) {
    const int px = static_cast<int>(i % camera.width);
    const int py = static_cast<int>(i / camera.width);
    const Ray ray = camera_ray(camera, px, py);
    RayClip out;
    out.dir = ray.dir;
    out.t_near = 0.0f;
    out.t_far = 1e30f;
    out.hit = clip_ray_to_box(ray, box, out.t_near, out.t_far) ? 1 : 0;
    device[i] = out;
  });
  std::vector<RayClip> host(static_cast<size_t>(count));
  HV_CUDA_CHECK(cudaMemcpy(host.data(), device, count * sizeof(RayClip), cudaMemcpyDeviceToHost));
  HV_CUDA_CHECK(cudaFree(device));
  return host;
}

std::vector<float> gpu_round_trip_values(const StepArrays& host, bool packed) {
  const HostStep packed_host = pack(host, true);  // lives until the copy has finished
  DeviceStep step = packed ? DeviceStep::upload(packed_host) : DeviceStep::upload(host.view());
  HV_CUDA_CHECK(cudaDeviceSynchronize());
  const StepView view = step.view();
  const int64_t count = static_cast<int64_t>(view.vertex_values.size());
  float* device = nullptr;
  HV_CUDA_CHECK(cudaMalloc(&device, (count > 0 ? count : 1) * sizeof(float)));
  // Reads every array through the device view: value + first vertex x + tet count.
  cuda_parallel_for(count, [=] __device__(int64_t i) {
    device[i] = view.vertex_values[i] + view.vertices[i].x + static_cast<float>(view.tets.size());
  });
  std::vector<float> result(static_cast<size_t>(count));
  HV_CUDA_CHECK(cudaMemcpy(result.data(), device, count * sizeof(float), cudaMemcpyDeviceToHost));
  HV_CUDA_CHECK(cudaFree(device));
  return result;
}

}  // namespace hv::test
