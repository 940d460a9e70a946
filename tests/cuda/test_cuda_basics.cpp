// [cuda] The GPU runs the same kernels/ functions as the CPU and gets the same answers.
// Without a GPU every test says why and passes (nothing to check there).
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "cuda_fixtures.h"
#include "cuda_or_skip.h"
#include "render/cuda_device.h"
#include "stream/device_step.h"

using namespace hv;
using hv::test::have_cuda_device;

TEST_CASE("a GPU is found and described", "[cuda]") {
  if (!have_cuda_device()) return;
  const auto gpu = find_cuda_device();
  REQUIRE(gpu);
  CHECK_FALSE(gpu->name.empty());
  CHECK(gpu->multiprocessors > 0);
  CHECK(gpu->total_bytes > gpu->free_bytes / 2);
  INFO(gpu->name);
}

TEST_CASE("primary rays and box clipping agree on CPU and GPU", "[cuda]") {
  if (!have_cuda_device()) return;
  const CameraView camera =
      make_camera_view({3, 2, 4}, {0.5f, 0.5f, 0.5f}, {0, 0, 1}, 30.0f, 64, 48);
  Box3f box;
  box.extend(Vec3f{0, 0, 0});
  box.extend(Vec3f{1, 1, 1});
  const auto gpu = test::gpu_camera_rays(camera, box);
  REQUIRE(gpu.size() == 64u * 48u);
  int mismatches = 0, hits = 0;
  for (int py = 0; py < 48; ++py)
    for (int px = 0; px < 64; ++px) {
      const Ray ray = camera_ray(camera, px, py);
      float t0 = 0, t1 = 1e30f;
      const bool hit = clip_ray_to_box(ray, box, t0, t1);
      const test::RayClip& g = gpu[static_cast<size_t>(py * 64 + px)];
      hits += hit;
      const bool same =
          (g.hit != 0) == hit && length(g.dir - ray.dir) < 1e-6f &&
          (!hit || (std::abs(g.t_near - t0) < 1e-5f && std::abs(g.t_far - t1) < 1e-5f));
      mismatches += !same;
    }
  CHECK(hits > 100);
  CHECK(mismatches == 0);
}

TEST_CASE("a step uploads to the GPU and reads back", "[cuda][sanitize]") {
  if (!have_cuda_device()) return;
  StepArrays host;
  for (int i = 0; i < 1000; ++i) {
    host.vertices.push_back({static_cast<float>(i), 0, 0});
    host.vertex_values.push_back(0.5f * static_cast<float>(i));
  }
  host.tets.resize(7, Tet{{0, 1, 2, 3}});
  host.kd_nodes.push_back(KdNode{0, KdNode::pack(KdNode::kLeaf, 0), -1});
  CHECK(DeviceStep::bytes_for(host.view()) >= host.bytes());
  // From a view (one copy per array) and from a packed, page-locked HostStep (one copy).
  for (const bool packed : {false, true}) {
    INFO("packed: " << packed);
    const auto result = test::gpu_round_trip_values(host, packed);
    REQUIRE(result.size() == 1000);
    int wrong = 0;
    for (int i = 0; i < 1000; ++i)
      wrong += result[static_cast<size_t>(i)] != 1.5f * static_cast<float>(i) + 7.0f;
    CHECK(wrong == 0);
  }
}
