// hv-render: Volume-render frames from an hv store.
//   hv-render run.hvs --scene shot.toml -o 'frames/f.%04d.exr' [--png] [--frames 0-263:2]
//             [--method single|multi|reference] [--size 1024x1024] [--field NAME]
//             [--stats stats.json] [--force] [--device cpu|cuda]
//             [--host-cache 8GiB] [--gpu-cache 8GiB] [--shard I/N]
//   hv-render --merge-stats stats.json
// --frames lists the store steps shown, in order; output frame i shows the i-th (wrapping, or
// clamped with the scene's animation.step_mode) and is numbered i (docs/scene.md).
#include <filesystem>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/error.h"
#include "core/launcher.h"
#include "core/parse.h"
#include "render/cached_step_source.h"
#include "render/cuda_device.h"
#include "render/frame_loop.h"
#include "render/frame_stats_merge.h"
#include "render/scene.h"
#include "store/store_reader.h"
#include "stream/cuda_device_level.h"
#include "stream/store_loader.h"

namespace {

struct RenderOptions {
  std::string store;
  std::string scene;
  std::string output;
  bool png = false;
  std::string frames;
  std::string method;
  std::string size;
  std::string field;
  std::string stats;
  bool force = false;
  std::string device = "cpu";
  std::string amr_storage;        // the backend's default when empty
  std::string multi_pass_launch;  // the backend's default when empty
  std::string host_cache;
  std::string gpu_cache;
  std::string shard;        // I/N; empty: from the launcher's variables, else all frames
  std::string merge_stats;  // --merge-stats: the shards' stats into this file, nothing rendered
};

int merge_stats(const std::string& path) {
  const hv::MergedStats merged = hv::merge_frame_stats(path);
  spdlog::info("{}: {} shards merged: {} frames, {} rendered, {} kept, {} failed", path,
               merged.shards, merged.frames, merged.rendered, merged.skipped, merged.failed);
  if (merged.failed > 0)
    spdlog::error("{} frames failed (listed in {}); rerun their shards", merged.failed, path);
  return merged.exit_code;
}

uint64_t cache_capacity(const std::string& text, const char* flag) {
  if (text.empty()) return 0;  // from the free memory
  const uint64_t bytes = hv::parse_byte_size(text);
  if (bytes == 0) hv::fail(hv::ExitCode::usage, "{} {}: a cache needs room for a step", flag, text);
  return bytes;
}

std::string known_variables(const hv::Manifest& manifest) {
  std::string list;
  for (const auto& v : manifest.variables) list += (list.empty() ? "" : ", ") + v.name;
  return list.empty() ? "none" : list;
}

int render(const RenderOptions& opt, const hv::CommonOptions& common) {
  if (!opt.merge_stats.empty()) return merge_stats(opt.merge_stats);
  if (opt.store.empty())
    hv::fail(hv::ExitCode::usage, "a store directory is required (hv-render run.hvs ...)");
  if (opt.output.empty())
    hv::fail(hv::ExitCode::usage, "-o/--output is required (e.g. -o 'frames/f.%04d.exr')");
  hv::Scene scene = opt.scene.empty() ? hv::Scene{} : hv::load_scene(opt.scene);
  if (!opt.method.empty()) scene.method = hv::parse_method(opt.method, "--method");
  if (!opt.size.empty()) {
    const hv::ImageSize size = hv::parse_image_size(opt.size);
    scene.width = size.width;
    scene.height = size.height;
  }
  if (!opt.field.empty()) scene.field = opt.field;
  hv::check_frame_pattern(opt.output);
  hv::DeviceOptions device =
      hv::parse_device_options(opt.device, opt.amr_storage, opt.multi_pass_launch);
  const bool cuda = device.device == hv::Device::cuda;
  const hv::Environment env = hv::process_environment();
  const hv::Shard shard = hv::resolve_shard(opt.shard, env);
  const int visible_gpus = cuda ? hv::cuda_device_count() : 0;
  if (visible_gpus > 0) {  // none: the renderer below says why (no GPU, no CUDA backend)
    // One GPU per rank: the local rank picks it unless --device cuda:K does.
    const hv::DeviceChoice choice = hv::choose_cuda_device(device.cuda_device, visible_gpus, env);
    device.cuda_device = choice.device;
    spdlog::info("CUDA device {}: {}", choice.device, choice.reason);
    if (choice.shared)
      spdlog::warn("more local ranks than visible GPUs: device {} is shared with other ranks",
                   choice.device);
  }
  // The backend first, so that a machine without a GPU says so before any work is done.
  hv::Renderer renderer(device);

  const hv::StoreReader reader = hv::StoreReader::open(opt.store);
  const hv::Manifest& manifest = reader.manifest();
  if (manifest.variables.empty())
    hv::fail(hv::ExitCode::invalid_input, "{}: the store holds no variable to render", opt.store);
  const std::string field = scene.field.empty() ? manifest.variables.front().name : scene.field;
  if (manifest.variable_index(field) < 0)
    hv::fail(hv::ExitCode::usage, "{}: field \"{}\" is not in the store (it has {})",
             !opt.field.empty() ? std::string("--field") : scene.source, field,
             known_variables(manifest));

  // Shading needs the stored gradients; a store made without them says so in its settings.
  if (scene.lighting.enabled && !manifest.settings.value("gradients", true))
    hv::fail(hv::ExitCode::usage,
             "{}: the store has no gradients (hv-preprocess --no-gradients), which shading needs; "
             "turn it off in the scene ([lighting] enabled = false)",
             opt.store);

  std::vector<int64_t> steps;
  const int64_t step_count = static_cast<int64_t>(reader.step_count());
  if (step_count == 0)
    hv::fail(hv::ExitCode::invalid_input, "{}: the store has no steps", opt.store);
  if (opt.frames.empty()) {
    for (int64_t s = 0; s < step_count; ++s) steps.push_back(s);
  } else {
    steps = hv::parse_index_list(opt.frames);
    for (int64_t s : steps)
      if (s < 0 || s >= step_count)
        hv::fail(hv::ExitCode::usage, "--frames {}: step {} is not in the store (steps 0-{})",
                 opt.frames, s, step_count - 1);
  }

  hv::FrameLoopOptions loop;
  loop.output_pattern = opt.output;
  loop.png = opt.png;
  loop.force = opt.force;
  loop.schedule = hv::make_schedule(steps, scene.frame_count, scene.step_mode);
  const int64_t movie_frames = static_cast<int64_t>(loop.schedule.size());
  if (shard.sharded()) {
    // This shard's block of the output frames: each frame of the movie in exactly one shard.
    loop.frames = hv::shard_block(movie_frames, shard);
    spdlog::info("shard {} (from {}): frames {}-{} of 0-{}", shard.text(), shard.source,
                 loop.frames->first, loop.frames->end() - 1, movie_frames - 1);
  }
  for (const auto& s : manifest.steps) loop.step_times.push_back(s.time);
  loop.domain = manifest.domain;
  loop.field = field;
  if (!scene.transfer_function.range) {
    const auto [lo, hi] = reader.value_range(size_t(manifest.variable_index(field)));
    loop.data_range = hv::ScalarRange{lo, hi};
  }
  loop.progress = common.progress;

  const std::filesystem::path out_dir = std::filesystem::path(opt.output).parent_path();
  if (!out_dir.empty()) std::filesystem::create_directories(out_dir);

  // A scene models no more than it needs (DESIGN.md decision 10): one variable, gradients
  // only for shading, KD stage 2 only for the single-pass method.
  const hv::StepNeeds needs{field, scene.lighting.enabled, scene.method == hv::Method::single_pass};
  // Steps come through the cache hierarchy (lib/stream): its thread reads the next frames'
  // steps while this one renders and, with the CUDA backend, uploads them on its own stream
  // into the GPU level (L1), whose copies the kernels read.
  hv::CacheSettings cache;
  std::unique_ptr<hv::DeviceLevel> gpu_level;
  if (cuda) {
    std::string why;
    gpu_level = hv::make_cuda_device_level(&why);
    if (!gpu_level) hv::fail(hv::ExitCode::runtime, "--device cuda: {}", why);
    cache.device = gpu_level.get();
  }
  cache.host_capacity = cache_capacity(opt.host_cache, "--host-cache");
  cache.device_capacity = cache_capacity(opt.gpu_cache, "--gpu-cache");
  if (cache.device_capacity != 0 && !cuda)
    spdlog::warn("--gpu-cache has no effect with --device {}", opt.device);
  hv::CachedStepSource source(hv::make_store_loader(reader, needs), step_count, cache);

  spdlog::info("{}: {} frames of {} ({} steps listed, {}), {}x{}, method {}, field {}", opt.store,
               loop.schedule.size(), scene.source, steps.size(),
               hv::step_mode_name(scene.step_mode), scene.width, scene.height,
               hv::method_name(scene.method), field);
  const hv::FrameLoopResult result = hv::run_frame_loop(scene, loop, source, renderer);
  if (!opt.stats.empty())
    hv::write_frame_stats(shard.sharded() ? hv::shard_stats_path(opt.stats, shard) : opt.stats,
                          scene, loop, result, opt.store);
  spdlog::info("{} rendered, {} kept, {} failed in {:.2f} s", result.rendered, result.skipped,
               result.failed, result.total_s);
  if (const hv::StepCache* steps_cache = source.cache()) {
    const hv::CacheCounters counters = steps_cache->counters();
    spdlog::info("cache: host {} (peak {}), {} reads, {} evictions",
                 hv::format_bytes(steps_cache->host_capacity()),
                 hv::format_bytes(counters.peak_host_bytes), counters.loads,
                 counters.host_evictions);
    if (steps_cache->uses_device()) {
      spdlog::info(
          "cache: GPU {} (peak {}), {} uploads, {} evictions{}",
          hv::format_bytes(steps_cache->device_capacity()),
          hv::format_bytes(counters.peak_device_bytes), counters.uploads, counters.device_evictions,
          counters.device_shrinks > 0
              ? fmt::format(", shrunk {} times after out-of-memory", counters.device_shrinks)
              : std::string());
    }
  }
  if (result.interrupted_by != 0) {
    spdlog::warn(
        "interrupted by signal {}: {} frames written; run again to finish (frames "
        "already written are kept)",
        result.interrupted_by, result.rendered);
    return static_cast<int>(result.exit_code());  // 130 (SIGINT) or 143 (SIGTERM)
  }

  const hv::ExitCode code = result.exit_code();
  if (code == hv::ExitCode::partial) {
    std::string list;
    for (const auto& f : result.frames)
      if (f.status == hv::FrameStatus::failed)
        list += (list.empty() ? "" : ", ") + std::to_string(f.frame);
    spdlog::error("{} of {} frames failed: {}{}", result.failed, result.frames.size(), list,
                  opt.stats.empty() ? "" : " (listed in " + opt.stats + ")");
    return static_cast<int>(code);
  }
  if (code != hv::ExitCode::ok) {
    for (const auto& f : result.frames)
      if (f.status == hv::FrameStatus::failed)
        hv::fail(code, "no frame could be rendered; frame {} (step {}): {}", f.frame, f.step,
                 f.error);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Volume-render frames from an hv store", "hv-render"};
  hv::CommonOptions common;
  hv::add_common_options(app, common);
  RenderOptions opt;
  // Store and output are checked in render(), not by CLI11, so that an unknown flag is the
  // error reported for `hv-render --no-such-flag`.
  app.add_option("store", opt.store, "The store directory (run.hvs) made by hv-preprocess");
  app.add_option("--scene", opt.scene, "Scene file (TOML, docs/scene.md); defaults when omitted");
  app.add_option("-o,--output", opt.output,
                 "Frame file pattern with one integer conversion: frames/f.%04d.exr or .png");
  app.add_flag("--png", opt.png, "With an .exr pattern, also write an sRGB PNG beside each EXR");
  app.add_option("--frames", opt.frames,
                 "Store steps to show, in order (0-263:2, 1,4,9); default all. Output frame i "
                 "shows the i-th and is numbered i");
  app.add_option("--method", opt.method, "single, multi or reference (overrides the scene)");
  app.add_option("--size", opt.size, "Image size WxH (overrides the scene), e.g. 1024x1024");
  app.add_option("--field", opt.field, "Variable to render (overrides the scene)");
  app.add_option("--stats", opt.stats, "Write per-frame times, steps and bytes read as JSON");
  app.add_flag("--force", opt.force, "Overwrite existing frames (default: keep them)");
  app.add_option("--device", opt.device,
                 "cpu, or cuda (cuda:K for device K; by default the launcher's local rank picks "
                 "one) when built with the CUDA backend");
  app.add_option("--amr-storage", opt.amr_storage,
                 "GPU storage of the AMR samples: texture (one per patch; the default), packed "
                 "(one atlas), linear (as on the CPU)");
  app.add_option("--multi-pass-launch", opt.multi_pass_launch,
                 "Multi-pass: per-pass (one launch per peel; the GPU's default) or one-kernel "
                 "(each pixel's whole loop; the CPU's default)");
  app.add_option("--host-cache", opt.host_cache,
                 "Host memory for cached steps (8GiB, 512MiB); default half the free memory");
  app.add_option("--gpu-cache", opt.gpu_cache,
                 "GPU memory for cached steps (--device cuda); default 70% of the free memory");
  app.add_option("--shard", opt.shard,
                 "Render shard I of N (from 0), a contiguous block of the output frames, e.g. "
                 "2/8; default from Slurm or MPI variables (docs/cluster.md), else all frames");
  app.add_option("--merge-stats", opt.merge_stats,
                 "Merge the shards' --stats files (STATS.shard_I_of_N.json) into STATS, check "
                 "that every frame exists, and exit");
  return hv::run_app(app, common, argc, argv, [&]() -> int { return render(opt, common); });
}
