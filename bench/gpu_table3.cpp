// The paper's Tables 2 and 3 on the synthetic turbine, in one process and without VTK, so it
// runs on a GPU machine that has none of the Debian packages (scripts/gpu-bundle):
//  1. the turbine's steps are generated in memory (hv-synth's generator) and preprocessed into
//     a store (preprocess_source, the same code as hv-preprocess): per-step time by stage and
//     stored bytes by section (Table 2);
//  2. step 1 (a delta step) is read back from disk with the page cache dropped, once with what
//     single-pass needs and once with what multi-pass needs: SSD -> host (Table 3, rows 1-4);
//  3. per AMR storage (linear, texture objects, packed atlas): host -> GPU, AMR storage and the
//     rest apart, and device bytes (rows 5-9);
//  4. per method and storage (and multi-pass launch): render time at --image (median of
//     --frames), with the demo scene's view and transfer function (rows 10-11);
//  5. accuracy at --check-size: each GPU image against the CPU image of the same settings
//     (MSE, linear RGBA) and against the reference integrator (RMSE, PSNR, visible share);
//  6. with --sweep, issue 9's settings sweep on the GPU: per method, AMR samples per voxel,
//     pre-integration off and its table size, each timed at --image and measured as in 5.
// Without a GPU the steps 3-4 run on the CPU backend (to check the driver anywhere).
//
//   bench_gpu_table3 --size tiny|small|large --dir DIR [--image 1024] [--frames 5]
//                    [--check-size 256] [--steps 2] [--threads 0] [--compress none|zstd]
//                    [--scene configs/turbine_orbit.toml] [--skip-cpu] [--preprocess-only]
//                    [--sweep]
//
// Prints one JSON object on stdout and a readable summary on stderr.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/parallel.h"
#include "image_error.h"
#include "preprocess/preprocess.h"
#include "render/cuda_device.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "store/store_reader.h"
#include "stream/cuda_device_level.h"
#include "stream/step_cache.h"
#include "stream/store_loader.h"
#include "synth/turbine_series.h"

namespace fs = std::filesystem;
using namespace hv;
using hv::bench::median;
using hv::bench::mse;
using hv::bench::psnr;
using hv::bench::visible_share;

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Writes back and drops the store's pages from the page cache, so the next read comes from
// the disk (as root the whole cache is dropped too; elsewhere that part is skipped).
bool drop_page_cache(const std::string& dir) {
  bool all = true;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const int fd = ::open(entry.path().c_str(), O_RDONLY);
    if (fd < 0) continue;
    ::fdatasync(fd);
    all = ::posix_fadvise(fd, 0, 0, POSIX_FADV_DONTNEED) == 0 && all;
    ::close(fd);
  }
  if (FILE* f = std::fopen("/proc/sys/vm/drop_caches", "w")) {
    ::sync();
    std::fputs("1\n", f);
    std::fclose(f);
  }
  return all;
}

const char* kStageNames[] = {
    "generate", "cell_to_point", "tetrahedralize", "connectivity", "rigid", "gradients", "amr",
    "kd",       "write"};

nlohmann::json stage_json(const StageTimes& t, double steps) {
  const double values[] = {t.import_s,
                           t.cell_to_point_s,
                           t.tetrahedralize_s,
                           t.connectivity_s,
                           t.rigid_s,
                           t.gradients_s,
                           t.amr_s,
                           t.kd_s,
                           t.write_s};
  nlohmann::json j;
  for (size_t i = 0; i < std::size(values); ++i) j[kStageNames[i]] = values[i] / steps;
  j["total"] = t.total() / steps;
  return j;
}

struct Config {
  Method method;
  std::string storage;
  std::string launch;
};

// An image's error against the reference (the CPU reference integrator at the check size).
nlohmann::json error_json(const FrameImage& image, const FrameImage& reference) {
  const double e = mse(image, reference);
  return {{"rmse", std::sqrt(e)},
          {"psnr_vs_reference", psnr(e)},
          {"visible_share", visible_share(image, reference)}};
}

// One point of the settings sweep (issue 9): what changes from the scene's settings.
struct SweepPoint {
  const char* sweep;
  float fine = 0.0f, coarse = 0.0f;  // AMR samples per voxel (0: the scene's)
  bool preintegration = true;
  int table = 0;  // 0: the scene's
};

const SweepPoint kSweep[] = {
    {"default"},
    {"amr_sampling", 0.5f, 2.5f},
    {"amr_sampling", 1.0f, 5.0f},
    {"amr_sampling", 4.0f, 20.0f},
    {"amr_sampling", 8.0f, 40.0f},
    {"preintegration", 0.0f, 0.0f, false},
    {"preintegration", 0.0f, 0.0f, true, 64},
    {"preintegration", 0.0f, 0.0f, true, 256},
    {"preintegration", 0.0f, 0.0f, true, 4096},
};

// Issue 6's benchmark with the GPU level: frames over steps 0,1,2,0,1,2,... through a cache
// that holds two steps in each level, so every frame needs a step read and uploaded while the
// one before renders. Per frame: wall time, render time (set_step and render), and the load it
// waited for; the goal is a steady wall time within 10% of max(render, load).
nlohmann::json stream_run(const StoreReader& reader, const StepNeeds& needs,
                          const RenderSettings& settings, const CameraView& camera, int frames,
                          bool gpu) {
  if (reader.step_count() < 3 || frames < 6)
    fail(ExitCode::usage, "--stream-frames needs at least 6 frames and --steps 3 or more");
  std::vector<int64_t> schedule;
  for (int f = 0; f < frames; ++f) schedule.push_back(f % 3);
  const StepLoader loader = make_store_loader(reader, needs);
  // Room for two of the largest step (steps differ a little: blanking, AMR re-gridding).
  uint64_t step_bytes = 0;
  for (int64_t step = 0; step < 3; ++step) {
    LoadTimes probe;
    step_bytes = std::max(step_bytes, loader(step, probe, false).bytes());
  }
  std::unique_ptr<DeviceLevel> level = gpu ? make_cuda_device_level() : nullptr;
  StepCache cache(loader, StepPriority::for_schedule(schedule, int64_t(reader.step_count())),
                  {.host_capacity = 2 * step_bytes, .device_capacity = 2 * step_bytes},
                  level.get());
  Renderer renderer(gpu ? parse_device_options("cuda", "texture", "per-pass") : DeviceOptions{});
  std::vector<double> wall_ms, render_ms, load_ms, wait_ms;
  const auto run_start = Clock::now();
  for (int f = 0; f < frames; ++f) {
    const auto start = Clock::now();
    StepLease lease = cache.acquire_frame(f);
    const double waited = ms_since(start);
    const auto render_start = Clock::now();
    renderer.set_step(lease.host_view(), lease.on_device() ? &lease.view() : nullptr);
    const FrameImage image = renderer.render(camera, settings);
    render_ms.push_back(ms_since(render_start));
    wall_ms.push_back(ms_since(start));
    wait_ms.push_back(waited);
    load_ms.push_back(lease.stats().load_s() * 1e3);
    (void)image;
  }
  const double total = ms_since(run_start);
  // The first frames fill the pipeline; the steady state is the rest.
  const std::vector<double> steady_wall(wall_ms.begin() + 3, wall_ms.end());
  const std::vector<double> steady_render(render_ms.begin() + 3, render_ms.end());
  const std::vector<double> steady_load(load_ms.begin() + 3, load_ms.end());
  const double bound = std::max(median(steady_render), median(steady_load));
  nlohmann::json j{
      {"frames", frames},
      {"step_bytes", step_bytes},
      {"level", gpu ? "L1 (GPU) over L2" : "L2 (host)"},
      {"total_ms", total},
      {"steady_wall_ms_median", median(steady_wall)},
      {"steady_render_ms_median", median(steady_render)},
      {"steady_load_ms_median", median(steady_load)},
      {"steady_wait_ms_median", median(std::vector<double>(wait_ms.begin() + 3, wait_ms.end()))},
      {"wall_over_max_render_load", median(steady_wall) / bound},
      {"loads", cache.counters().loads},
      {"uploads", cache.counters().uploads}};
  std::fprintf(stderr,
               "stream (%s): steady wall %.1f ms per frame, render %.1f, load %.1f: %.0f%% of "
               "max(render, load)\n",
               gpu ? "GPU" : "CPU", median(steady_wall), median(steady_render), median(steady_load),
               100.0 * median(steady_wall) / bound);
  return j;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"The paper's Tables 2 and 3 on the synthetic turbine", "bench_gpu_table3"};
  std::string size_name = "tiny", dir, compress = "none", scene_path = "configs/turbine_orbit.toml";
  int image = 1024, frames = 5, check_size = 256, steps = 2, threads = 0;
  bool skip_cpu = false, preprocess_only = false, pregenerate = false, sweep = false;
  int stream_frames = 0;
  app.add_option("--size", size_name)->check(CLI::IsMember({"tiny", "small", "large"}));
  app.add_option("--dir", dir, "Scratch directory for the store (replaced)")->required();
  app.add_option("--image", image)->check(CLI::Range(16, 8192));
  app.add_option("--frames", frames)->check(CLI::Range(1, 1000));
  app.add_option("--check-size", check_size)->check(CLI::Range(16, 4096));
  app.add_option("--steps", steps, "Steps to preprocess (at least 2: step 1 is a delta)")
      ->check(CLI::Range(2, 1000));
  app.add_option("--threads", threads, "Preprocessing threads (0: all cores)");
  app.add_option("--compress", compress)->check(CLI::IsMember({"zstd", "none"}));
  app.add_option("--scene", scene_path);
  app.add_flag("--skip-cpu", skip_cpu, "No CPU comparison (GPU render times only)");
  app.add_option("--stream-frames", stream_frames,
                 "Animation through the cache (L2 and L1 of two steps) over steps 0,1,2,0,...: "
                 "wall time per frame against render and load (0: none; needs --steps 3)");
  app.add_flag("--preprocess-only", preprocess_only, "Stop after Table 2 (keeps the store)");
  app.add_flag("--pregenerate", pregenerate,
               "Make every step in memory first, so the preprocessing wall time per step (steps "
               "overlapped as in hv-preprocess) is measured without the generator");
  app.add_flag("--sweep", sweep,
               "Issue 9's settings sweep: per method, AMR samples per voxel, pre-integration "
               "off and its table size, timed and measured against the reference");
  bool verbose = false;
  app.add_flag("-v,--verbose", verbose, "Log every step's stage times");
  CLI11_PARSE(app, argc, argv);
  if (sweep && skip_cpu) {
    std::fprintf(stderr,
                 "bench_gpu_table3: --sweep measures against the CPU reference: drop --skip-cpu\n");
    return int(ExitCode::usage);
  }
  spdlog::set_level(verbose ? spdlog::level::debug : spdlog::level::warn);

  try {
    nlohmann::json out;
    const SynthSize size = parse_synth_size(size_name);
    out["case"] = size_name;
    set_thread_count(threads);
    out["threads"] = thread_count();

    // 1. Generate and preprocess (Table 2).
    const TurbineGenerator generator(turbine_case(size), 1, 0.0);
    StepSource source;
    source.name = std::string("synthetic turbine (") + size_name + ")";
    for (int s = 0; s < steps; ++s) {
      source.source_steps.push_back(s);
      source.times.push_back(generator.time_of(s));
    }
    for (const char* name : {"vorticity_magnitude", "pressure"}) {
      source.variables.push_back({name, Association::point, Association::cell, true, true});
    }
    source.settings = {{"synthetic", size_name}, {"seed", 1}};
    std::vector<HybridStep> made;
    double generate_s = 0.0;
    if (pregenerate) {
      const auto start = std::chrono::steady_clock::now();
      for (int s = 0; s < steps; ++s) made.push_back(generator.make_step(s));
      generate_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      std::fprintf(stderr, "generated %d steps in %.1f s\n", steps, generate_s);
    }
    source.read = [&](int64_t index, uint64_t* flipped) {
      *flipped = 0;
      if (!pregenerate) return generator.make_step(int(index));
      return std::move(made[size_t(index)]);  // each step is read once
    };
    const std::string store = (fs::path(dir) / "store").string();
    fs::remove_all(store);
    fs::create_directories(dir);
    PreprocessOptions options;
    options.output = store;
    options.codec = compress == "zstd" ? Codec::zstd : Codec::none;
    options.created_by = "bench_gpu_table3";
    const PreprocessReport report = preprocess_source(source, options);
    nlohmann::json pre;
    pre["steps"] = report.steps;
    pre["wall_s"] = report.wall_s;
    if (pregenerate) {
      pre["generate_s"] = generate_s;
      pre["wall_per_step_s"] = report.wall_s / double(steps);
    }
    pre["per_step_s"] = stage_json(report.times, double(report.steps));
    pre["base_mb"] = double(report.base_bytes) / 1e6;
    pre["store_mb"] = double(report.store_bytes) / 1e6;
    for (uint32_t kind = 1; kind < report.section_bytes.size(); ++kind) {
      if (report.section_bytes[kind] == 0) continue;
      pre["section_mb_per_step"][section_kind_name(SectionKind(kind))] =
          double(report.section_bytes[kind]) / 1e6 / double(report.steps);
    }
    out["preprocess"] = pre;
    std::fprintf(stderr,
                 "preprocess: %d steps, %.2f s per step by stage (%d threads), wall %.1f s, store "
                 "%.1f MB\n",
                 steps, report.times.total() / double(report.steps), thread_count(), report.wall_s,
                 double(report.store_bytes) / 1e6);
    if (preprocess_only) {
      std::printf("%s\n", out.dump(1).c_str());
      return 0;
    }

    std::string why;
    const auto gpu = find_cuda_device(&why);
    out["gpu"] = gpu ? gpu->name : "none (" + why + ")";

    // 2. SSD -> host: step 1 with what each method needs, page cache dropped.
    const StoreReader reader = StoreReader::open(store);
    const Scene scene = load_scene(scene_path);
    const std::string field = scene.field.empty() ? "vorticity_magnitude" : scene.field;
    const bool shading = scene.lighting.enabled;
    nlohmann::json load;
    HostStep step_spm, step_mpm;  // page-locked with a GPU, as the cache's L2 holds them
    for (const bool spm : {true, false}) {
      out["page_cache_dropped"] = drop_page_cache(store);
      ReadStats stats;
      const auto start = Clock::now();
      HostStep host = reader.read_step(1, StepNeeds{field, shading, spm}, &stats, gpu.has_value());
      const double wall = ms_since(start);
      nlohmann::json row{{"bytes", stats.bytes_read},
                         {"read_ms", stats.read_s * 1e3},
                         {"decompress_ms", stats.decompress_s * 1e3},
                         {"reconstruct_ms", stats.reconstruct_s * 1e3},
                         {"total_ms", wall},
                         {"host_step_bytes", host.bytes()}};
      load[spm ? "single_pass" : "multi_pass"] = row;
      std::fprintf(stderr, "SSD->host %-11s %8.1f ms (%.1f MB read)\n",
                   spm ? "single-pass" : "multi-pass", wall, double(stats.bytes_read) / 1e6);
      (spm ? step_spm : step_mpm) = std::move(host);
    }
    out["ssd_to_host"] = load;
    const StepView& view = step_spm.view();
    out["tets"] = view.tets.size();
    out["amr_patches"] = view.patches.size();
    out["amr_samples"] = view.amr_values.size();

    Scene framed = scene;
    framed.width = framed.height = image;
    const CameraView camera = framed.camera_view(0, view.domain);
    Scene checked = scene;
    checked.width = checked.height = check_size;
    const CameraView check_camera = checked.camera_view(0, view.domain);
    auto settings_for = [&](Method method) {
      RenderSettings s = scene.render_settings({view.value_min, view.value_max}, view.domain);
      s.method = method;
      return s;
    };

    // The CPU images at the check size: each method and the reference (ground truth).
    std::vector<FrameImage> cpu_images(3);
    FrameImage reference;
    const Method methods[] = {Method::single_pass, Method::multi_pass, Method::reference};
    if (!skip_cpu || !gpu) {
      for (int m = 0; m < 3; ++m) {
        Renderer cpu;
        cpu.set_step((methods[m] == Method::multi_pass ? step_mpm : step_spm).view());
        const auto start = Clock::now();
        cpu_images[m] = cpu.render(check_camera, settings_for(methods[m]));
        out["cpu_check"][method_name(methods[m])]["ms"] = ms_since(start);
      }
      reference = cpu_images[2];
      for (int m = 0; m < 2; ++m) {
        out["cpu_check"][method_name(methods[m])]["psnr_vs_reference"] =
            psnr(mse(cpu_images[m], reference));
      }
    }

    // 3-5. Per storage: upload; per method: render time and accuracy.
    std::vector<Config> configs;
    const std::vector<std::string> storages =
        gpu ? std::vector<std::string>{"linear", "texture", "packed"}
            : std::vector<std::string>{"cpu"};
    for (const std::string& storage : storages) {
      configs.push_back({Method::single_pass, storage, "per-pass"});
      configs.push_back({Method::multi_pass, storage, "per-pass"});
      if (gpu) configs.push_back({Method::multi_pass, storage, "one-kernel"});
    }
    if (gpu) configs.push_back({Method::reference, "linear", "per-pass"});
    for (const Config& config : configs) {
      const HostStep& host = config.method == Method::multi_pass ? step_mpm : step_spm;
      const RenderSettings settings = settings_for(config.method);
      Renderer renderer(gpu ? parse_device_options("cuda", config.storage, config.launch)
                            : DeviceOptions{});
      auto start = Clock::now();
      renderer.set_step(host.view());
      const double set_step_ms = ms_since(start);
      const DeviceTimes step_times = renderer.device_times();
      nlohmann::json row{
          {"method", method_name(config.method)},    {"amr_storage", config.storage},
          {"multi_pass_launch", config.launch},      {"set_step_ms", set_step_ms},
          {"upload_ms", step_times.step_upload_ms},  {"amr_upload_ms", step_times.amr_upload_ms},
          {"pack_ms", step_times.pack_ms},           {"device_bytes", step_times.device_bytes},
          {"amr_device_bytes", step_times.amr_bytes}};
      // The reference is the ground truth, not a contender: it is timed at the check size.
      const bool full = config.method != Method::reference;
      const CameraView& timed_camera = full ? camera : check_camera;
      renderer.render(timed_camera, settings);  // warm-up (BVHs, tables)
      std::vector<double> kernel_ms, frame_ms;
      for (int f = 0; f < (full ? frames : 1); ++f) {
        const FrameImage frame = renderer.render(timed_camera, settings);
        frame_ms.push_back(frame.stats.ms);
        kernel_ms.push_back(renderer.device_times().kernel_ms);
      }
      row["image"] = full ? image : check_size;
      row["frame_ms_median"] = median(frame_ms);
      row["kernel_ms_median"] = median(kernel_ms);
      row["passes"] = renderer.device_times().passes;
      if (!cpu_images[0].rgba.empty()) {
        const FrameImage small = renderer.render(check_camera, settings);
        const int m = config.method == Method::single_pass  ? 0
                      : config.method == Method::multi_pass ? 1
                                                            : 2;
        row["mse_vs_cpu"] = mse(small, cpu_images[m]);
        row.update(error_json(small, reference));
      }
      std::fprintf(stderr,
                   "%-11s %-8s %-10s upload %8.1f ms (AMR %7.1f, pack %7.1f) %6.1f MB  frame "
                   "%8.2f ms  kernel %8.2f ms  mse %.1e\n",
                   method_name(config.method), config.storage.c_str(), config.launch.c_str(),
                   step_times.step_upload_ms, step_times.amr_upload_ms, step_times.pack_ms,
                   double(step_times.device_bytes) / 1e6, median(frame_ms), median(kernel_ms),
                   row.value("mse_vs_cpu", -1.0));
      out["runs"].push_back(row);
    }
    // 6. The settings sweep, with the default AMR storage and launch.
    const std::vector<Method> swept =
        sweep ? std::vector<Method>{Method::single_pass, Method::multi_pass}
              : std::vector<Method>{};
    for (const Method method : swept) {
      const HostStep& host = method == Method::multi_pass ? step_mpm : step_spm;
      Renderer renderer(gpu ? parse_device_options("cuda", "texture", "per-pass")
                            : DeviceOptions{});
      renderer.set_step(host.view());
      for (const SweepPoint& point : kSweep) {
        RenderSettings settings = settings_for(method);
        if (point.fine > 0) {
          settings.fine_samples_per_voxel = point.fine;
          settings.coarse_samples_per_voxel = point.coarse;
        }
        settings.preintegration = point.preintegration;
        if (point.table > 0) settings.preintegration_table_size = point.table;
        renderer.render(camera, settings);  // warm-up (tables)
        std::vector<double> frame_ms, kernel_ms;
        for (int f = 0; f < frames; ++f) {
          frame_ms.push_back(renderer.render(camera, settings).stats.ms);
          kernel_ms.push_back(renderer.device_times().kernel_ms);
        }
        nlohmann::json row{{"sweep", point.sweep},
                           {"method", method_name(method)},
                           {"amr_storage", gpu ? "texture" : "cpu"},
                           {"fine", settings.fine_samples_per_voxel},
                           {"coarse", settings.coarse_samples_per_voxel},
                           {"preintegration", settings.preintegration},
                           {"table", settings.preintegration_table_size},
                           {"image", image},
                           {"frame_ms_median", median(frame_ms)},
                           {"kernel_ms_median", median(kernel_ms)}};
        row.update(error_json(renderer.render(check_camera, settings), reference));
        std::fprintf(
            stderr, "sweep %-11s AMR %g/%g %-14s frame %8.2f ms  PSNR %5.1f dB  visible %5.2f%%\n",
            method_name(method), settings.fine_samples_per_voxel, settings.coarse_samples_per_voxel,
            settings.preintegration
                ? ("preint " + std::to_string(settings.preintegration_table_size)).c_str()
                : "point samples",
            median(frame_ms), row["psnr_vs_reference"].get<double>(),
            100.0 * row["visible_share"].get<double>());
        out["sweep"].push_back(row);
      }
    }
    if (stream_frames > 0)
      out["stream"] =
          stream_run(reader, StepNeeds{field, shading, false}, settings_for(Method::multi_pass),
                     camera, stream_frames, bool(gpu));
    std::printf("%s\n", out.dump(1).c_str());
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_gpu_table3: %s\n", e.what());
    return int(e.code());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_gpu_table3: %s\n", e.what());
    return 1;
  }
  return 0;
}
