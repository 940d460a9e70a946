// [cuda] The GPU renders the same image as the CPU (DESIGN.md decision 1): every method, every
// AMR storage, MSE below 1e-6 in linear premultiplied RGBA on a hybrid step made in code.
#include <cmath>
#include <string>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "cuda_render_fixture.h"
#include "render/gpu.h"

using namespace hv;

namespace {

bool have_gpu() {
  std::string why;
  if (find_gpu(&why)) return true;
  WARN("skipped: " << why);
  return false;
}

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
  if (!have_gpu()) return;
  const HostStep host = test::render_fixture_step();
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
        Renderer gpu;
        gpu.use_cuda({storage, launch});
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
          CHECK(gpu.gpu_times().passes >= 2);  // two overlapping blocks: at least two layers
          CHECK(image.stats.max_layers == reference.stats.max_layers);
        }
      }
    }
  }
}

TEST_CASE("a small GPU render for compute-sanitizer", "[cuda][sanitize]") {
  if (!have_gpu()) return;
  const HostStep host = test::render_fixture_step();
  for (const char* storage : {"linear", "packed"}) {
    Renderer gpu;
    gpu.use_cuda({storage, "per-pass"});
    gpu.set_step(host.view());
    const FrameImage image =
        gpu.render(test::fixture_camera(24), test::fixture_settings(Method::multi_pass));
    CHECK(coverage(image) > 0.2);
  }
}

TEST_CASE("the CUDA backend without a device is a clear error", "[cuda]") {
  std::string why;
  if (find_gpu(&why)) return;  // only meaningful on a machine without a GPU
  Renderer renderer;
  try {
    renderer.use_cuda();
    FAIL("use_cuda succeeded without a device");
  } catch (const Error& e) {
    CHECK(std::string(e.what()).find("no usable CUDA device") != std::string::npos);
    CHECK(e.code() == ExitCode::runtime);
  }
}
