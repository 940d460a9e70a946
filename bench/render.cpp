// Ray-casting benchmark: ms per frame of the single-pass and multi-pass methods on the CPU
// backend, and each one's error (RMSE, PSNR over linear RGBA) against the reference integrator.
// Data: the in-code hybrid fixture of tests/fixtures/render_fixtures.h at a chosen refinement, or
// one step of a store (--store DIR --field NAME [--step N]).
//   bench_render [--refine 4] [--sizes 512,1024] [--reference-size 256] [-j N]
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

#include "core/parallel.h"
#include "render/renderer.h"
#include "store/store_reader.h"
#include "tests/fixtures/render_fixtures.h"

using namespace hv;

int main(int argc, char** argv) {
  CLI::App app{"Ray-casting benchmark (CPU backend)", "bench_render"};
  int refine = 4, reference_size = 256, threads = 0, repeats = 3;
  size_t step_index = 0;
  std::vector<int> sizes{512, 1024};
  std::string store, field;
  app.add_option("--refine", refine, "resolution factor of the in-code hybrid fixture");
  app.add_option("--sizes", sizes, "image sizes (square)")->delimiter(',');
  app.add_option("--reference-size", reference_size, "image size of the error comparison");
  app.add_option("--repeats", repeats, "frames timed per method and size (the best is kept)");
  app.add_option("--store", store, "a store to read the step from instead of the fixture");
  app.add_option("--field", field, "the store's variable");
  app.add_option("--step", step_index, "the store's step");
  app.add_option("-j", threads, "threads (0: all cores)");
  CLI11_PARSE(app, argc, argv);
  set_thread_count(threads);

  StepArrays step;
  CameraView (*camera_for)(int) = test::hybrid_camera;
  const auto t_load = std::chrono::steady_clock::now();
  if (!store.empty()) {
    const StoreReader reader = StoreReader::open(store);
    step = unpack(reader.read_step(step_index, StepNeeds{field, true, true}));
  } else {
    step = test::hybrid_fixture(refine);
  }
  const double load_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_load).count();
  std::printf(
      "step: %zu tets, %zu boundary triangles, %zu patches, %zu AMR samples, %zu KD nodes "
      "(built/read in %.2f s), %d threads\n",
      step.tets.size(), step.boundary.size(), step.patches.size(), step.amr_values.size(),
      step.kd_nodes.size(), load_s, thread_count());

  Renderer renderer;
  const auto t_set = std::chrono::steady_clock::now();
  renderer.set_step(step.view());
  std::printf(
      "set_step (boundary BVH): %.1f ms\n",
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_set).count());
  auto settings_for = [&](Method method) {
    RenderSettings settings = test::hybrid_settings(method);
    if (!store.empty()) {
      settings.tf_min = step.value_min;
      settings.tf_max = step.value_max > step.value_min ? step.value_max : step.value_min + 1;
    }
    return settings;
  };
  // A store's step gets a camera framing its domain.
  auto camera = [&](int size) {
    if (store.empty()) return camera_for(size);
    const Vec3f c = step.domain.center(), d = step.domain.size();
    return make_camera_view(c + Vec3f{1.2f * d.x, -0.9f * d.y, 0.7f * d.z}, c, {0, 0, 1}, 40.0f,
                            size, size);
  };

  for (int size : sizes) {
    for (Method method : {Method::single_pass, Method::multi_pass}) {
      double best = 1e30, best_cpu = 1e30;
      FrameImage image;
      for (int r = 0; r < repeats; ++r) {
        const std::clock_t cpu0 = std::clock();
        image = renderer.render(camera(size), settings_for(method));
        const double cpu_ms = 1000.0 * double(std::clock() - cpu0) / CLOCKS_PER_SEC;
        best = std::min(best, image.stats.ms);
        best_cpu = std::min(best_cpu, cpu_ms);
      }
      // Process CPU time next to wall time: on a shared machine the wall time says little.
      std::printf(
          "%dx%d %-6s %9.1f ms/frame wall, %9.1f ms CPU (best of %d)  steps %llu  "
          "layers<=%d  nan %llu  bound hits %llu\n",
          size, size, method_name(method), best, best_cpu, repeats,
          (unsigned long long)image.stats.steps, image.stats.max_layers,
          (unsigned long long)image.stats.nan_samples, (unsigned long long)image.stats.bound_hits);
    }
  }
  const FrameImage reference =
      renderer.render(camera(reference_size), settings_for(Method::reference));
  std::printf("%dx%d reference %9.1f ms/frame wall\n", reference_size, reference_size,
              reference.stats.ms);
  for (Method method : {Method::single_pass, Method::multi_pass}) {
    const FrameImage image = renderer.render(camera(reference_size), settings_for(method));
    std::printf("%dx%d %-6s vs reference: RMSE %.5f  PSNR %.2f dB\n", reference_size,
                reference_size, method_name(method), test::rmse(image, reference),
                test::psnr(image, reference));
  }
  return 0;
}
