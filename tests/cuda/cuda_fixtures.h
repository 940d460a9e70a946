// Test-only GPU launches (tests/cuda/cuda_fixtures.cu) of shared kernels/ functions.
#pragma once

#include <cstdint>
#include <vector>

#include "core/math.h"
#include "kernels/camera.h"
#include "store/host_step.h"

namespace hv::test {

struct RayClip {
  Vec3f dir;
  float t_near;
  float t_far;
  int32_t hit;
};

std::vector<RayClip> gpu_camera_rays(const CameraView& camera, const Box3f& box);
// `packed`: through a page-locked HostStep (one copy), else per array from the view.
std::vector<float> gpu_round_trip_values(const StepArrays& host, bool packed);

}  // namespace hv::test
