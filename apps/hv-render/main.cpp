// hv-render: Volume-render frames (and a movie) from an hv store.
//   hv-render run.hvs --scene shot.toml -o 'frames/f.%04d.exr' [--png] [--steps 0-263:2]
//             [--frames 0-99] [--set key=value ...] [--range lo,hi] [--movie out.mp4]
//             [--dry-run] [--preview] [--method single|multi|reference] [--size 1024x1024]
//             [--field NAME] [--stats stats.json] [--force] [--device cpu|cuda|cuda:K]
//             [--host-cache 8GiB] [--gpu-cache 8GiB] [--shard I/N]
//   hv-render --merge-stats stats.json
// The movie is the scene and --steps: output frame i shows the i-th listed step (wrapping, or
// clamped with the scene's animation.step_mode) and is numbered i (docs/scene.md). --frames
// picks the output frames rendered now, so that pieces of one movie rendered apart (a job
// array) give the frames a single run would.
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>
#include <CLI/CLI.hpp>

#include "core/cli.h"
#include "core/error.h"
#include "core/launcher.h"
#include "core/parse.h"
#include "render/auto_framing.h"
#include "render/cached_step_source.h"
#include "render/cuda_device.h"
#include "render/frame_loop.h"
#include "render/frame_plan.h"
#include "render/frame_stats_merge.h"
#include "render/movie.h"
#include "render/scene.h"
#include "render_command.h"
#include "store/manifest.h"
#include "store/store_reader.h"
#include "stream/cuda_device_level.h"
#include "stream/store_loader.h"

namespace {

namespace fs = std::filesystem;

constexpr double kRangeLow = 0.005, kRangeHigh = 0.995;  // the automatic range's percentiles
constexpr int kPreviewDivisor = 4;                       // --preview: a quarter of each side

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

// "--range 0,40": two numbers, the first below the second.
hv::ScalarRange parse_range(const std::string& text) {
  const size_t comma = text.find(',');
  char* end = nullptr;
  hv::ScalarRange range;
  bool ok = comma != std::string::npos;
  if (ok) {
    const std::string lo = text.substr(0, comma), hi = text.substr(comma + 1);
    range.lo = std::strtof(lo.c_str(), &end);
    ok = end != lo.c_str() && *end == '\0';
    range.hi = std::strtof(hi.c_str(), &end);
    ok = ok && end != hi.c_str() && *end == '\0';
  }
  if (!ok || !std::isfinite(range.lo) || !std::isfinite(range.hi))
    hv::fail(hv::ExitCode::usage, "--range {}: expected LO,HI (e.g. --range 0,40)", text);
  if (!(range.hi > range.lo))
    hv::fail(hv::ExitCode::usage, "--range {}: {} is not below {}", text, range.lo, range.hi);
  return range;
}

// "frames/f.%04d.exr" -> "frames/f.%04d.preview.exr": previews never replace the real frames.
std::string preview_path(const std::string& path) {
  const fs::path p(path);
  return (p.parent_path() / (p.stem().string() + ".preview" + p.extension().string())).string();
}

// A quarter of each side (at least 16 pixels), half the AMR samples, and the fast multi-pass
// method in place of the reference integrator.
void make_preview(hv::Scene& scene) {
  scene.width = std::max(16, scene.width / kPreviewDivisor);
  scene.height = std::max(16, scene.height / kPreviewDivisor);
  scene.fine_samples_per_voxel *= 0.5f;
  scene.coarse_samples_per_voxel *= 0.5f;
  if (scene.method == hv::Method::reference) scene.method = hv::Method::multi_pass;
  if (scene.annotations.font_size > 0)
    scene.annotations.font_size = std::max(8, scene.annotations.font_size / kPreviewDivisor);
}

// The output folder exists and takes files, or the message says which folder and why.
void prepare_output_folder(const std::string& pattern) {
  const fs::path dir = fs::path(pattern).parent_path();
  const std::string shown = dir.empty() ? std::string(".") : dir.string();
  std::error_code ec;
  if (!dir.empty() && !fs::is_directory(dir, ec)) {
    fs::create_directories(dir, ec);
    if (ec)
      hv::fail(hv::ExitCode::usage, "-o {}: cannot create the output folder {}: {}", pattern, shown,
               ec.message());
  }
  if (::access(shown.c_str(), W_OK) != 0)
    hv::fail(hv::ExitCode::usage, "-o {}: the output folder {} is not writable: {}", pattern, shown,
             std::strerror(errno));
}

// The transfer function's automatic range: the 0.5 and 99.5 percentiles of the field's values
// over every step (one peak cannot flatten it), or the store's min and max before histograms.
hv::ScalarRange automatic_range(const hv::StoreReader& reader, size_t variable,
                                const std::string& field) {
  if (const auto q = reader.value_quantiles(variable, kRangeLow, kRangeHigh)) {
    spdlog::info(
        "transfer function range [{}, {}]: the 0.5-99.5 percentiles of {} over every "
        "step of the store (--range or transfer_function.range to choose one)",
        q->first, q->second, field);
    return {q->first, q->second};
  }
  const auto [lo, hi] = reader.value_range(variable);
  spdlog::info(
      "transfer function range [{}, {}]: min and max of {} over every step (the store "
      "predates value histograms; hv-preprocess --force writes them, for percentiles)",
      lo, hi, field);
  return {lo, hi};
}

// The backend and its options as frame recipes name them (render/frame_digest.h).
std::string renderer_identity(const hv::DeviceOptions& device) {
  std::string id = hv::device_name(device.device);
  if (device.amr_storage)
    id += std::string(" amr_storage=") + hv::amr_storage_name(*device.amr_storage);
  if (device.multi_pass_launch)
    id += std::string(" launch=") + hv::multi_pass_launch_name(*device.multi_pass_launch);
  return id;
}

int render(hv::RenderCommand& opt, const hv::CommonOptions& common) {
  if (!opt.merge_stats.empty()) return merge_stats(opt.merge_stats);
  if (opt.store.empty())
    hv::fail(hv::ExitCode::usage, "a store directory is required (hv-render run.hvs ...)");
  if (opt.output.empty())
    hv::fail(hv::ExitCode::usage, "-o/--output is required (e.g. -o 'frames/f.%04d.exr')");
  hv::Scene scene = opt.scene.empty() ? hv::parse_scene("", "<defaults>", ".", opt.sets)
                                      : hv::load_scene(opt.scene, opt.sets);
  if (!opt.method.empty()) scene.method = hv::parse_method(opt.method, "--method");
  if (!opt.size.empty()) {
    const hv::ImageSize size = hv::parse_image_size(opt.size);
    scene.width = size.width;
    scene.height = size.height;
  }
  if (!opt.field.empty()) scene.field = opt.field;
  if (!opt.range.empty()) scene.transfer_function.range = parse_range(opt.range);
  if (opt.preview) {
    make_preview(scene);
    opt.output = preview_path(opt.output);
    if (!opt.movie.empty()) opt.movie = preview_path(opt.movie);
  }
  hv::check_frame_pattern(opt.output);
  hv::MovieJob movie;
  if (!opt.movie.empty()) {
    movie.ffmpeg = hv::find_program("ffmpeg");
    if (movie.ffmpeg.empty())
      hv::fail(hv::ExitCode::runtime,
               "--movie {}: ffmpeg is not on PATH (install it, e.g. apt-get install ffmpeg, or "
               "leave out --movie and make the movie from the PNG frames later)",
               opt.movie);
    const bool png_pattern = fs::path(opt.output).extension() == ".png";
    if (!png_pattern && !opt.png) {
      opt.png = true;
      spdlog::info("--movie: writing a PNG beside each EXR for ffmpeg (as --png)");
    }
    movie.frame_pattern =
        png_pattern ? opt.output : fs::path(opt.output).replace_extension(".png").string();
    movie.frame_rate = scene.frame_rate;
    movie.output = opt.movie;
    hv::check_movie_job(movie);
  }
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
  const size_t variable = static_cast<size_t>(manifest.variable_index(field));

  // Shading needs the stored gradients; a store made without them says so in its settings.
  if (scene.lighting.enabled && !manifest.settings.value("gradients", true))
    hv::fail(
        hv::ExitCode::usage,
        "{}: the store has no gradients (hv-preprocess --no-gradients), which shading needs; "
        "turn it off in the scene ([lighting] enabled = false, or --set lighting.enabled=false)",
        opt.store);

  const int64_t step_count = static_cast<int64_t>(reader.step_count());
  if (step_count == 0)
    hv::fail(hv::ExitCode::invalid_input, "{}: the store has no steps", opt.store);
  std::vector<int64_t> steps;
  if (opt.steps.empty()) {
    for (int64_t s = 0; s < step_count; ++s) steps.push_back(s);
  } else {
    // A list of steps is a sequence: "0,0,0" shows step 0 three times.
    steps = hv::parse_index_list(opt.steps, hv::Repeats::keep, "--steps");
    for (int64_t s : steps)
      if (s < 0 || s >= step_count)
        hv::fail(hv::ExitCode::usage, "--steps {}: step {} is not in the store (steps 0-{})",
                 opt.steps, s, step_count - 1);
  }

  hv::FrameLoopOptions loop;
  loop.output_pattern = opt.output;
  loop.png = opt.png;
  loop.force = opt.force;
  loop.schedule = hv::make_schedule(steps, scene.frame_count, scene.step_mode);
  const int64_t frame_count = static_cast<int64_t>(loop.schedule.size());
  loop.frames = opt.frames.empty() ? hv::FrameRange::all(frame_count)
                                   : hv::parse_frame_range(opt.frames, frame_count);
  if (shard.sharded()) {
    // This shard's block of the frames asked for: each frame in exactly one shard.
    const hv::IndexBlock block = hv::shard_block(loop.frames->count(), shard);
    loop.frames =
        hv::FrameRange{loop.frames->first + block.first, loop.frames->first + block.end() - 1};
    spdlog::info("shard {} (from {}): frames {} of 0-{}", shard.text(), shard.source,
                 hv::format_frame_range(*loop.frames), frame_count - 1);
  }
  for (const auto& s : manifest.steps) {
    loop.step_times.push_back(s.time);
    loop.step_data.push_back(hv::checksum_hex(s.chunk.checksum));
  }
  loop.store_identity =
      hv::checksum_hex(manifest.fingerprint) + "/" + hv::checksum_hex(manifest.base.checksum);
  loop.renderer = renderer_identity(device);
  loop.domain = manifest.domain;
  loop.field = field;
  if (!scene.transfer_function.range) loop.data_range = automatic_range(reader, variable, field);
  loop.progress = common.progress;
  // The default opacity hides the part of the range where the field mostly lies (its free
  // stream), from the median of every value of the store.
  if (scene.transfer_function.default_opacity && !scene.transfer_function.data_units) {
    const hv::ScalarRange range = hv::resolve_range(
        scene.transfer_function, loop.data_range.value_or(hv::ScalarRange{0.0f, 1.0f}));
    const auto median = reader.value_quantiles(variable, 0.5, 0.5);
    const bool rising = hv::orient_default_opacity(scene.transfer_function, range,
                                                   median ? median->first : range.lo);
    spdlog::info(
        "opacity: the default ramp, hiding the {} quarter of the range{}",
        rising ? "lowest" : "highest",
        median ? fmt::format(" (where most of {}'s values lie; median {})", field, median->first)
               : std::string(" (the store predates value histograms)"));
  }

  // The automatic camera frames what the movie's first step shows (or its near-body blocks):
  // one step, the same for every piece of the movie.
  if (!scene.camera.position && scene.framing != hv::Framing::domain) {
    const hv::HostStep first =
        reader.read_step(static_cast<size_t>(loop.schedule.front()), {field, false, false});
    const hv::ScalarRange range = hv::resolve_range(
        scene.transfer_function, loop.data_range.value_or(hv::ScalarRange{0.0f, 1.0f}));
    loop.framing = hv::framing_box(scene.framing, first.view(),
                                   scene.render_settings(range, loop.domain), loop.domain);
    spdlog::info("camera framed on {} at step {}: [{}, {}, {}] to [{}, {}, {}]",
                 hv::framing_name(scene.framing), loop.schedule.front(), loop.framing->lo.x,
                 loop.framing->lo.y, loop.framing->lo.z, loop.framing->hi.x, loop.framing->hi.y,
                 loop.framing->hi.z);
  }

  // A scene models no more than it needs (DESIGN.md decision 10): one variable, gradients
  // only for shading, KD stage 2 only for the single-pass method.
  const hv::StepNeeds needs{field, scene.lighting.enabled, scene.method == hv::Method::single_pass};
  if (opt.dry_run) return hv::print_dry_run(scene, loop, reader, needs, renderer);

  prepare_output_folder(opt.output);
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

  spdlog::info(
      "{}: frames {} of a movie of {} ({}; {} steps listed, {}), {}x{}{}, method {}, "
      "field {}",
      opt.store, hv::format_frame_range(*loop.frames), frame_count, scene.source, steps.size(),
      hv::step_mode_name(scene.step_mode), scene.width, scene.height,
      opt.preview ? " (preview)" : "", hv::method_name(scene.method), field);
  const hv::FrameLoopResult result = hv::run_frame_loop(scene, loop, source, renderer);
  if (!opt.stats.empty())
    hv::write_frame_stats(shard.sharded() ? hv::shard_stats_path(opt.stats, shard) : opt.stats,
                          scene, loop, result, opt.store);
  spdlog::info("{} rendered, {} kept, {} failed in {:.2f} s", result.rendered, result.skipped,
               result.failed, result.total_s);
  if (const hv::StepCache* steps_cache = source.cache()) {
    const hv::CacheCounters counters = steps_cache->counters();
    spdlog::info("cache: host memory limit {}, most used {}; {} steps read, {} evicted",
                 hv::format_bytes(steps_cache->host_capacity()),
                 hv::format_bytes(counters.peak_host_bytes), counters.loads,
                 counters.host_evictions);
    if (steps_cache->uses_device()) {
      spdlog::info(
          "cache: GPU memory limit {}, most used {}; {} steps uploaded, {} evicted{}",
          hv::format_bytes(steps_cache->device_capacity()),
          hv::format_bytes(counters.peak_device_bytes), counters.uploads, counters.device_evictions,
          counters.device_shrinks > 0
              ? fmt::format(", limit lowered {} times after out-of-memory", counters.device_shrinks)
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
  if (!opt.movie.empty()) return hv::finish_movie(movie, frame_count);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Volume-render frames (and a movie) from an hv store", "hv-render"};
  hv::CommonOptions common;
  hv::add_common_options(app, common);
  hv::RenderCommand opt;
  // Store and output are checked in render(), not by CLI11, so that an unknown flag is the
  // error reported for `hv-render --no-such-flag`.
  app.add_option("store", opt.store, "The store directory (run.hvs) made by hv-preprocess");
  app.add_option("--scene", opt.scene, "Scene file (TOML, docs/scene.md); defaults when omitted");
  app.add_option("-o,--output", opt.output,
                 "Frame file pattern with one integer conversion: frames/f.%04d.exr or .png");
  app.add_flag("--png", opt.png, "With an .exr pattern, also write an sRGB PNG beside each EXR");
  app.add_option("--steps", opt.steps,
                 "Store steps the movie shows, in order (0-263:2, 1,4,9, 0,0,0); default all. "
                 "Output frame i shows the i-th (see animation.frames, step_mode)");
  app.add_option("--frames", opt.frames,
                 "Output frames to render now: A-B, A or A- (default: the whole movie); pieces "
                 "rendered apart match one whole run");
  app.add_option("--set", opt.sets,
                 "Override a scene key: --set image.size=[1024,576] --set "
                 "transfer_function.colormap_name=Viridis (TOML values; repeat it)")
      ->expected(1)
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
  app.add_option("--range", opt.range,
                 "Transfer function range LO,HI (default: 0.5-99.5 percentiles over the store)");
  app.add_option("--movie", opt.movie,
                 "After the frames, make this movie with ffmpeg (out.mp4) at the scene's frame "
                 "rate");
  app.add_flag("--dry-run", opt.dry_run,
               "Print the resolved scene, the frame-to-step schedule, what would be kept or "
               "rendered, the bytes read and an estimated time; render nothing");
  app.add_flag("--preview", opt.preview,
               "A quarter of the size, half the samples, into f.NNNN.preview.png (quick look)");
  app.add_option("--method", opt.method, "single, multi or reference (overrides the scene)");
  app.add_option("--size", opt.size, "Image size WxH (overrides the scene), e.g. 1024x1024");
  app.add_option("--field", opt.field, "Variable to render (overrides the scene)");
  app.add_option("--stats", opt.stats, "Write per-frame times, steps and bytes read as JSON");
  app.add_flag("--force", opt.force,
               "Render every frame again (default: keep frames whose "
               "digest shows the same settings)");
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
