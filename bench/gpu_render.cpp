// GPU rendering benchmark (issue 7, the paper's Table 3 columns that this driver can fill):
// a hybrid step built in code at a chosen scale (tests/fixtures/cuda_render_fixture.h: two
// overlapping hexahedral blocks, a tiled two-level AMR), rendered with every method, AMR
// storage and multi-pass launch at 1024x1024. Per configuration: step upload (and atlas
// packing) time, device bytes, the median kernel time over --frames frames, and the MSE against
// the CPU image of the same settings (at --check-size). Prints one JSON object.
//   bench_gpu_render [--scale S] [--size N] [--frames F] [--check-size M]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "image_error.h"
#include "render/cuda_device.h"
#include "tests/fixtures/cuda_render_fixture.h"

using namespace hv;
using hv::bench::median;
using hv::bench::mse;

int main(int argc, char** argv) {
  int scale = 8, size = 1024, frames = 7, check_size = 256;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    const int value = std::atoi(argv[i + 1]);
    if (flag == "--scale")
      scale = value;
    else if (flag == "--size")
      size = value;
    else if (flag == "--frames")
      frames = value;
    else if (flag == "--check-size")
      check_size = value;
    else {
      std::fprintf(stderr, "bench_gpu_render: unknown flag %s\n", argv[i]);
      return 2;
    }
  }
  std::string why;
  const auto gpu = find_cuda_device(&why);
  if (!gpu) {
    std::fprintf(stderr, "bench_gpu_render: %s\n", why.c_str());
    return 1;
  }
  try {
    const auto t0 = std::chrono::steady_clock::now();
    const StepArrays host = test::render_fixture_step(scale);
    const double build_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    nlohmann::json out;
    out["gpu"] = gpu->name;
    out["scale"] = scale;
    out["image"] = std::to_string(size) + "x" + std::to_string(size);
    out["tets"] = host.tets.size();
    out["amr_patches"] = host.patches.size();
    out["amr_samples"] = host.amr_values.size();
    out["host_step_bytes"] = host.bytes();
    out["fixture_build_s"] = build_s;
    struct Config {
      Method method;
      const char* storage;
      const char* launch;
    };
    std::vector<Config> configs;
    for (const char* storage : {"linear", "texture", "packed"}) {
      configs.push_back({Method::multi_pass, storage, "per-pass"});
      configs.push_back({Method::multi_pass, storage, "one-kernel"});
      configs.push_back({Method::single_pass, storage, "per-pass"});
    }
    configs.push_back({Method::reference, "linear", "per-pass"});
    for (const Config& config : configs) {
      const RenderSettings settings = test::fixture_settings(config.method);
      Renderer renderer(parse_device_options("cuda", config.storage, config.launch));
      renderer.set_step(host.view());
      const DeviceTimes step_times = renderer.device_times();
      const CameraView camera = test::fixture_camera(size);
      std::vector<double> kernel_ms, total_ms;
      const int count = config.method == Method::reference ? 2 : frames;
      renderer.render(camera, settings);  // warm-up
      for (int f = 0; f < count; ++f) {
        const FrameImage image = renderer.render(camera, settings);
        kernel_ms.push_back(renderer.device_times().kernel_ms);
        total_ms.push_back(image.stats.ms);
      }
      const CameraView small = test::fixture_camera(check_size);
      Renderer cpu;
      cpu.set_step(host.view());
      const double error = mse(renderer.render(small, settings), cpu.render(small, settings));
      nlohmann::json row;
      row["method"] = method_name(config.method);
      row["amr_storage"] = config.storage;
      row["multi_pass_launch"] = config.launch;
      row["step_upload_ms"] = step_times.step_upload_ms;
      row["atlas_pack_ms"] = step_times.pack_ms;
      row["device_bytes"] = step_times.device_bytes;
      row["amr_device_bytes"] = step_times.amr_bytes;
      row["kernel_ms_median"] = median(kernel_ms);
      row["frame_ms_median"] = median(total_ms);
      row["passes"] = renderer.device_times().passes;
      row["mse_vs_cpu"] = error;
      out["runs"].push_back(row);
      std::fprintf(stderr,
                   "%-9s %-8s %-10s kernel %8.2f ms  frame %8.2f ms  upload %8.1f ms  mse %.2e\n",
                   method_name(config.method), config.storage, config.launch, median(kernel_ms),
                   median(total_ms), step_times.step_upload_ms, error);
    }
    std::printf("%s\n", out.dump(1).c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_gpu_render: %s\n", e.what());
    return 1;
  }
  return 0;
}
