// [cuda] The GPU renders the same image as the CPU (DESIGN.md decision 1): every method, every
// AMR storage, MSE below 1e-6 in linear premultiplied RGBA on a hybrid step made in code.
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "cuda_or_skip.h"
#include "cuda_render_fixture.h"
#include "render/cuda_device.h"
#include "render_fixtures.h"
#include "stream/cuda_device_level.h"
#include "stream/step_cache.h"

using namespace hv;
using hv::test::have_cuda_device;

namespace {

double mse(const FrameImage& a, const FrameImage& b) {
  double sum = 0;
  for (size_t i = 0; i < a.rgba.size(); ++i) {
    const Vec4f d = a.rgba[i] - b.rgba[i];
    sum += double(d.x) * d.x + double(d.y) * d.y + double(d.z) * d.z + double(d.w) * d.w;
  }
  return sum / (4.0 * static_cast<double>(a.rgba.size()));
}

double coverage(const FrameImage& image) {
  size_t covered = 0;
  for (const Vec4f& p : image.rgba) covered += p.w > 0.05f;
  return static_cast<double>(covered) / static_cast<double>(image.rgba.size());
}

}  // namespace

TEST_CASE("GPU images equal CPU images for every method and AMR storage", "[cuda]") {
  if (!have_cuda_device()) return;
  const StepArrays host = test::render_fixture_step();
  const CameraView camera = test::fixture_camera(96);
  for (Method method : {Method::multi_pass, Method::single_pass, Method::reference}) {
    const RenderSettings settings = test::fixture_settings(method);
    Renderer cpu;
    cpu.set_step(host.view());
    const FrameImage reference = cpu.render(camera, settings);
    REQUIRE(coverage(reference) > 0.2);
    for (const char* storage : {"linear", "texture", "packed"}) {
      for (const char* launch : {"per-pass", "one-kernel"}) {
        if (method != Method::multi_pass && std::string(launch) == "one-kernel") continue;
        INFO(method_name(method) << " / " << storage << " / " << launch);
        Renderer gpu(parse_device_options("cuda", storage, launch));
        gpu.set_step(host.view());
        const FrameImage image = gpu.render(camera, settings);
        REQUIRE(image.rgba.size() == reference.rgba.size());
        const double error = mse(image, reference);
        CAPTURE(error);
        CHECK(error < 1e-6);
        CHECK(image.stats.bound_hits == 0);
        int nan_pixels = 0;
        for (const Vec4f& p : image.rgba) nan_pixels += !(std::isfinite(p.x) && std::isfinite(p.w));
        CHECK(nan_pixels == 0);
        if (method == Method::multi_pass && std::string(launch) == "per-pass") {
          CHECK(gpu.device_times().passes >= 2);  // two overlapping blocks: at least two layers
          CHECK(image.stats.max_layers == reference.stats.max_layers);
        }
      }
    }
  }
}

TEST_CASE("the GPU renders from the step cache's L1 copy", "[cuda][stream]") {
  if (!have_cuda_device()) return;
  std::string why;
  auto level = make_cuda_device_level(&why);
  REQUIRE(level != nullptr);
  StepLoader loader = [](int64_t, LoadTimes&, bool page_locked) {
    return pack(test::render_fixture_step(), page_locked);
  };
  StepCache cache(loader, StepPriority::for_schedule({0}, 1), {}, level.get());
  StepLease lease = cache.acquire_frame(0);
  REQUIRE(lease.on_device());
  const StepArrays host = test::render_fixture_step();
  const CameraView camera = test::fixture_camera(64);
  for (Method method : {Method::multi_pass, Method::single_pass}) {
    const RenderSettings settings = test::fixture_settings(method);
    Renderer cpu;
    cpu.set_step(host.view());
    const FrameImage reference = cpu.render(camera, settings);
    for (const char* storage : {"linear", "texture", "packed"}) {
      INFO(method_name(method) << " / " << storage);
      Renderer gpu(parse_device_options("cuda", storage, "per-pass"));
      gpu.set_step(lease.host_view(), &lease.view());
      // Over the resident copy only the AMR textures (and their patch table) are uploaded.
      if (std::string(storage) == "linear") CHECK(gpu.device_times().device_bytes == 0);
      const FrameImage image = gpu.render(camera, settings);
      const double error = mse(image, reference);
      CAPTURE(error);
      CHECK(error < 1e-6);
    }
  }
}

TEST_CASE("a small GPU render for compute-sanitizer", "[cuda][sanitize]") {
  if (!have_cuda_device()) return;
  const StepArrays host = test::render_fixture_step();
  for (const char* storage : {"linear", "packed"}) {
    Renderer gpu(parse_device_options("cuda", storage, "per-pass"));
    gpu.set_step(host.view());
    const FrameImage image =
        gpu.render(test::fixture_camera(24), test::fixture_settings(Method::multi_pass));
    CHECK(coverage(image) > 0.2);
  }
}

TEST_CASE("the CUDA backend without a device is a clear error", "[cuda]") {
  std::string why;
  if (find_cuda_device(&why)) return;  // only meaningful on a machine without a GPU
  try {
    Renderer renderer(DeviceOptions{Device::cuda});
    FAIL("a CUDA renderer was made without a device");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("no usable CUDA device") != std::string::npos);
    CHECK(e.code() == ExitCode::runtime);
  }
}

TEST_CASE("on the GPU too, the finest block wins where blocks overlap", "[cuda][overlap]") {
  if (!have_cuda_device()) return;
  // A fine block inside a coarse one, the coarse block's values transparent: every method's
  // image on the GPU is the fine block's alone, and the CPU's.
  const StepArrays both = test::fine_in_coarse_step(false), fine = test::fine_in_coarse_step(true);
  const CameraView camera =
      make_camera_view({-3.0f, -2.5f, 3.5f}, {1.5f, 1.5f, 1.55f}, {0, 0, 1}, 40.0f, 48, 48);
  for (Method method : {Method::multi_pass, Method::single_pass, Method::reference}) {
    RenderSettings settings = test::settings_for(method, 0.2f, 1.0f, 2, [](float s) {
      return Vec4f{0.8f, 0.5f, 0.2f, 2.5f * (s - 0.2f)};
    });
    settings.reference_step = 2e-3f;
    Renderer cpu;
    cpu.set_step(both.view());
    const FrameImage on_cpu = cpu.render(camera, settings);
    REQUIRE(coverage(on_cpu) > 0.05);
    for (const char* launch : {"per-pass", "one-kernel"}) {
      if (method != Method::multi_pass && std::string(launch) == "one-kernel") continue;
      INFO(method_name(method) << " / " << launch);
      Renderer gpu(parse_device_options("cuda", "linear", launch)),
          gpu_alone(parse_device_options("cuda", "linear", launch));
      gpu.set_step(both.view());
      gpu_alone.set_step(fine.view());
      const FrameImage image = gpu.render(camera, settings);
      const FrameImage alone = gpu_alone.render(camera, settings);
      CHECK(mse(image, on_cpu) < 1e-6);
      CHECK(mse(image, alone) < 1e-6);
      CHECK(image.stats.bound_hits == 0);
    }
  }
}
