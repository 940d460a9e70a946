#include "render/frame_loop.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <span>

#include <spdlog/spdlog.h>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/progress.h"
#include "image/image_output.h"
#include "stream/step_priority.h"

namespace hv {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// Position and width of the pattern's one integer conversion; throws when there is not one.
struct Conversion {
  size_t begin = 0, end = 0;
  bool zero_pad = false;
  int width = 0;
};

Conversion find_conversion(const std::string& pattern) {
  std::optional<Conversion> found;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') continue;
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      ++i;
      continue;
    }
    Conversion c;
    c.begin = i;
    size_t j = i + 1;
    if (j < pattern.size() && pattern[j] == '0') {
      c.zero_pad = true;
      ++j;
    }
    while (j < pattern.size() && pattern[j] >= '0' && pattern[j] <= '9') {
      c.width = c.width * 10 + (pattern[j] - '0');
      if (c.width > 32)
        fail(ExitCode::usage, "output pattern \"{}\": field width too large", pattern);
      ++j;
    }
    if (j >= pattern.size() || pattern[j] != 'd')
      fail(ExitCode::usage,
           "output pattern \"{}\": '%' must start an integer conversion such as %04d (or be %%)",
           pattern);
    if (found)
      fail(ExitCode::usage, "output pattern \"{}\": has more than one frame-number conversion",
           pattern);
    c.end = j + 1;
    found = c;
    i = j;
  }
  if (!found)
    fail(ExitCode::usage,
         "output pattern \"{}\": needs a frame-number conversion such as %04d (f.%04d.exr)",
         pattern);
  return *found;
}

std::string unescape_percent(const std::string& text) {
  std::string out;
  for (size_t i = 0; i < text.size(); ++i) {
    out += text[i];
    if (text[i] == '%' && i + 1 < text.size() && text[i + 1] == '%') ++i;
  }
  return out;
}

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// The files one frame produces.
struct FrameFiles {
  std::string exr;  // empty: none
  std::string png;  // empty: none
};

FrameFiles frame_files(const FrameLoopOptions& options, int64_t frame) {
  const std::string path = format_frame_path(options.output_pattern, frame);
  FrameFiles files;
  if (lower_extension(path) == ".png") {
    files.png = path;
  } else {
    files.exr = path;
    if (options.png) files.png = fs::path(path).replace_extension(".png").string();
  }
  return files;
}

}  // namespace

AcquiredStep DirectStepSource::acquire(int64_t frame, int64_t step) {
  (void)frame;
  AcquiredStep out;
  out.step = step;
  const auto start = Clock::now();
  if (!held_ || held_->step_index != step) {
    held_.reset();  // free the previous step before reading the next
    uint64_t bytes = 0;
    held_ = std::make_shared<const HostStep>(load_(step, bytes));
    out.bytes_read = bytes;
  }
  out.load_s = seconds_since(start);
  out.time = held_->time;
  out.view = held_->view();
  out.owner = held_;
  return out;
}

void check_frame_pattern(const std::string& pattern) {
  find_conversion(pattern);
  const std::string ext = lower_extension(pattern);
  if (ext != ".exr" && ext != ".png")
    fail(ExitCode::usage, "output pattern \"{}\": must end in .exr or .png", pattern);
}

std::string format_frame_path(const std::string& pattern, int64_t index) {
  const Conversion c = find_conversion(pattern);
  std::string number = std::to_string(index);
  if (static_cast<int>(number.size()) < c.width)
    number.insert(0, static_cast<size_t>(c.width) - number.size(), c.zero_pad ? '0' : ' ');
  return unescape_percent(pattern.substr(0, c.begin)) + number +
         unescape_percent(pattern.substr(c.end));
}

std::vector<int64_t> make_schedule(const std::vector<int64_t>& steps, int64_t frame_count,
                                   StepMode mode) {
  HV_CHECK(!steps.empty());
  const int64_t n = static_cast<int64_t>(steps.size());
  const int64_t count = frame_count > 0 ? frame_count : n;
  std::vector<int64_t> schedule(static_cast<size_t>(count));
  for (int64_t i = 0; i < count; ++i)
    schedule[i] = steps[static_cast<size_t>(mode == StepMode::wrap ? i % n : std::min(i, n - 1))];
  return schedule;
}

const char* frame_status_name(FrameStatus status) {
  switch (status) {
    case FrameStatus::rendered:
      return "rendered";
    case FrameStatus::skipped:
      return "skipped";
    case FrameStatus::failed:
      return "failed";
  }
  return "?";
}

ExitCode FrameLoopResult::exit_code() const {
  if (interrupted_by != 0) return exit_code_for_signal(interrupted_by);
  if (failed == 0) return ExitCode::ok;
  if (rendered + skipped > 0) return ExitCode::partial;
  for (const FrameRecord& f : frames)
    if (f.status == FrameStatus::failed) return f.error_code;
  return ExitCode::runtime;
}

FrameLoopResult run_frame_loop(const Scene& scene, const FrameLoopOptions& options,
                               FrameStepSource& source, FrameRenderer& renderer) {
  check_frame_pattern(options.output_pattern);
  // What killed runs left behind (their pids gone from this host) is removed; a live writer's
  // temporaries stay, another host's too (core/atomic_file.h).
  const std::string frame_dir = fs::path(options.output_pattern).parent_path().string();
  remove_stale_temporaries(frame_dir.empty() ? "." : frame_dir);
  // SIGINT/SIGTERM are checked between frames: what counts is a signal during this run.
  std::optional<InterruptGuard> interrupts;
  if (options.handle_interrupts) {
    reset_interrupt();
    interrupts.emplace();
  }
  const auto run_start = Clock::now();
  FrameLoopResult result;
  // Frames whose files all exist are kept; the source is told so (kSkippedFrame) and fetches
  // nothing for them.
  const int64_t frame_count = static_cast<int64_t>(options.schedule.size());
  std::vector<bool> kept(static_cast<size_t>(frame_count), false);
  std::vector<int64_t> fetch_schedule = options.schedule;
  for (int64_t frame = 0; frame < frame_count && !options.force; ++frame) {
    const FrameFiles files = frame_files(options, frame);
    bool all_exist = true;
    for (const std::string& f : {files.exr, files.png})
      if (!f.empty()) all_exist = all_exist && fs::exists(f);
    kept[static_cast<size_t>(frame)] = all_exist;
    if (all_exist) fetch_schedule[static_cast<size_t>(frame)] = kSkippedFrame;
  }
  source.set_schedule(fetch_schedule);

  Progress progress("frames", options.schedule.size(), parse_progress_mode(options.progress));
  // The step the renderer holds, kept alive here: the renderer's acceleration data point into
  // its buffers. `renderer_ready` is false until set_step succeeded for it.
  AcquiredStep held;
  bool renderer_ready = false;
  std::optional<RenderSettings> settings;
  for (int64_t frame = 0; frame < frame_count; ++frame) {
    FrameRecord record;
    record.frame = frame;
    record.step = options.schedule[static_cast<size_t>(frame)];
    if (record.step >= 0 && record.step < static_cast<int64_t>(options.step_times.size()))
      record.time = options.step_times[static_cast<size_t>(record.step)];
    const FrameFiles files = frame_files(options, frame);
    for (const std::string& f : {files.exr, files.png})
      if (!f.empty()) record.files.push_back(f);

    if (kept[static_cast<size_t>(frame)]) {
      record.status = FrameStatus::skipped;
      ++result.skipped;
      result.frames.push_back(std::move(record));
      progress.advance();
      continue;
    }

    if (interrupts && interrupt_requested()) {
      result.interrupted_by = interrupt_signal();
      spdlog::warn(
          "interrupted (signal {}) before frame {} of {}; the frames written are "
          "complete and a rerun skips them",
          result.interrupted_by, frame, frame_count);
      break;
    }
    try {
      if (held.owner && held.step != record.step) {
        held = AcquiredStep{};  // let the source free it before the next step is read
        renderer_ready = false;
      }
      auto t0 = Clock::now();
      AcquiredStep step = source.acquire(frame, record.step);
      record.bytes_read = step.bytes_read;
      record.cache = step.cache;
      record.time = step.time;
      record.load_ms = seconds_since(t0) * 1e3;

      if (!settings) {
        // The automatic range is the store's (or else the first step's) and is held, so that
        // colours mean the same in every frame of the run.
        const ScalarRange data =
            options.data_range.value_or(ScalarRange{step.view.value_min, step.view.value_max});
        result.range = resolve_range(scene.transfer_function, data);
        result.range_resolved = true;
        settings = scene.render_settings(result.range, options.domain);
        spdlog::info("transfer function range [{}, {}] ({})", result.range.lo, result.range.hi,
                     scene.transfer_function.range ? "from the scene"
                     : options.data_range          ? "over every step of the store"
                                                   : "from the first step");
      }
      t0 = Clock::now();
      if (!renderer_ready || step.owner != held.owner) {
        renderer_ready = false;  // a failed set_step must not leave a stale step behind
        held = step;
        renderer.set_step(step.view, step.device_view ? &*step.device_view : nullptr);
        renderer_ready = true;
      }
      const CameraView camera = scene.camera_view(frame, options.domain);
      FrameImage image = renderer.render(camera, *settings);
      record.render_ms = seconds_since(t0) * 1e3;
      record.render_stats = image.stats;
      if (image.stats.bound_hits > 0) {
        spdlog::warn(
            "frame {}: {} ray(s) stopped at a walk bound ({} walk(s); the image may miss "
            "parts of the volume there)",
            frame, image.stats.bound_rays, image.stats.bound_hits);
      }
      HV_CHECK(image.width == camera.width && image.height == camera.height);

      t0 = Clock::now();
      const std::span<const float> rgba(reinterpret_cast<const float*>(image.rgba.data()),
                                        image.rgba.size() * 4);
      if (!files.exr.empty()) {
        ExrMetadata meta;
        meta.step = record.step;
        meta.time = record.time;
        meta.world_to_camera = world_to_camera_matrix(camera);
        meta.has_camera = true;
        write_exr(files.exr, image.width, image.height, rgba, image.depth, meta);
      }
      if (!files.png.empty()) write_png(files.png, image.width, image.height, rgba);
      record.write_ms = seconds_since(t0) * 1e3;
      record.status = FrameStatus::rendered;
      ++result.rendered;
      spdlog::debug("frame {} (step {}): load {:.1f} ms, render {:.1f} ms, write {:.1f} ms", frame,
                    record.step, record.load_ms, record.render_ms, record.write_ms);
    } catch (const Error& e) {
      record.status = FrameStatus::failed;
      record.error = e.what();
      record.error_code = e.code();
      ++result.failed;
      spdlog::error("frame {} (step {}) failed: {}", frame, record.step, e.what());
    } catch (const std::exception& e) {
      record.status = FrameStatus::failed;
      record.error = e.what();
      record.error_code = ExitCode::runtime;
      ++result.failed;
      spdlog::error("frame {} (step {}) failed: {}", frame, record.step, e.what());
    }
    result.frames.push_back(std::move(record));
    progress.advance();
  }
  progress.finish();
  result.total_s = seconds_since(run_start);
  return result;
}

void write_frame_stats(const std::string& path, const Scene& scene, const FrameLoopOptions& options,
                       const FrameLoopResult& result, const std::string& store) {
  using nlohmann::json;
  json frames = json::array();
  json failed = json::array();
  uint64_t bytes = 0, nan_samples = 0, rays = 0, bound_hits = 0, bound_rays = 0;
  double render_ms = 0, load_ms = 0, write_ms = 0;
  double wait_ms = 0, cache_load_ms = 0;
  bool cached = false;
  for (const FrameRecord& f : result.frames) {
    json entry = {{"frame", f.frame},      {"step", f.step},
                  {"time", f.time},        {"status", frame_status_name(f.status)},
                  {"files", f.files},      {"bytes_read", f.bytes_read},
                  {"load_ms", f.load_ms},  {"render_ms", f.render_ms},
                  {"write_ms", f.write_ms}};
    if (f.status == FrameStatus::rendered) {
      entry["rays"] = f.render_stats.rays;
      entry["segments"] = f.render_stats.steps;
      entry["nan_samples"] = f.render_stats.nan_samples;
      entry["bound_hits"] = f.render_stats.bound_hits;
      entry["bound_rays"] = f.render_stats.bound_rays;
      entry["max_layers"] = f.render_stats.max_layers;
      entry["renderer_ms"] = f.render_stats.ms;
    }
    if (f.cache) {
      // The load's stages are reported by the first frame that used that load.
      const StepLoadStats& c = *f.cache;
      entry["source"] = cache_level_name(c.source);
      entry["wait_ms"] = c.wait_s * 1e3;
      entry["read_ms"] = c.read_s * 1e3;
      entry["decompress_ms"] = c.decompress_s * 1e3;
      entry["reconstruct_ms"] = c.reconstruct_s * 1e3;
      entry["upload_ms"] = c.upload_s * 1e3;
      wait_ms += c.wait_s * 1e3;
      cache_load_ms += c.load_s() * 1e3;
      cached = true;
    }
    if (f.status == FrameStatus::failed) {
      entry["error"] = f.error;
      entry["exit_code"] = static_cast<int>(f.error_code);
      failed.push_back(f.frame);
    }
    bytes += f.bytes_read;
    nan_samples += f.render_stats.nan_samples;
    rays += f.render_stats.rays;
    bound_hits += f.render_stats.bound_hits;
    bound_rays += f.render_stats.bound_rays;
    render_ms += f.render_ms;
    load_ms += f.load_ms;
    write_ms += f.write_ms;
    frames.push_back(std::move(entry));
  }
  json doc = {
      {"tool", "hv-render"},
      {"store", store},
      {"scene", scene.source},
      {"field", options.field},
      {"method", method_name(scene.method)},
      {"width", scene.width},
      {"height", scene.height},
      {"output", options.output_pattern},
      {"step_mode", step_mode_name(scene.step_mode)},
      {"frame_rate", scene.frame_rate},
      {"frames", frames},
      {"failed", failed},
      {"totals",
       {{"frames", result.frames.size()},
        {"rendered", result.rendered},
        {"skipped", result.skipped},
        {"failed", result.failed},
        {"bytes_read", bytes},
        {"load_ms", load_ms},
        {"render_ms", render_ms},
        {"write_ms", write_ms},
        {"rays", rays},
        {"nan_samples", nan_samples},
        {"bound_hits", bound_hits},
        {"bound_rays", bound_rays},
        {"wall_s", result.total_s}}},
      {"exit_code", static_cast<int>(result.exit_code())},
  };
  if (result.range_resolved) doc["range"] = {result.range.lo, result.range.hi};
  if (cached) {
    // The share of the load time (read, decompress, reconstruct, upload) that rendering hid:
    // what the frames did not wait for.
    doc["totals"]["wait_ms"] = wait_ms;
    doc["totals"]["cache_load_ms"] = cache_load_ms;
    doc["totals"]["load_hidden_share"] =
        cache_load_ms > 0 ? std::clamp(1.0 - wait_ms / cache_load_ms, 0.0, 1.0) : 1.0;
  }
  if (result.interrupted_by != 0) doc["interrupted_by_signal"] = result.interrupted_by;

  write_file_atomically(path, doc.dump(2) + "\n");
}

}  // namespace hv
