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
#include "image/annotate.h"
#include "image/image_output.h"
#include "render/frame_annotations.h"
#include "render/frame_digest.h"
#include "render/frame_plan.h"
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

namespace {

std::string render_reason(const FramePlan& plan) {
  std::string reason = frame_decision_name(plan.decision);
  for (size_t i = 0; i < plan.changed.size(); ++i)
    reason += (i == 0 ? ": " : ", ") + plan.changed[i];
  return reason;
}

// Writes the frame's files with its recipe and digest in their metadata; the PNG gets the
// scene's annotations (the EXR stays the clean linear image).
void write_frame(const FramePlan& plan, const FrameImage& image, const Scene& scene,
                 const RunPlan& run, const std::string& field) {
  const std::span<const float> rgba(reinterpret_cast<const float*>(image.rgba.data()),
                                    image.rgba.size() * 4);
  ImageText text;
  text[kDigestKey] = plan.digest;
  text[kRecipeKey] = plan.recipe.dump();
  if (!plan.files.exr.empty()) {
    ExrMetadata meta;
    meta.step = plan.step;
    meta.time = plan.time;
    meta.world_to_camera = world_to_camera_matrix(plan.camera);
    meta.has_camera = true;
    meta.text = text;
    write_exr(plan.files.exr, image.width, image.height, rgba, image.depth, meta);
  }
  if (plan.files.png.empty()) return;
  if (!scene.annotations.any()) {
    write_png(plan.files.png, image.width, image.height, rgba, text);
    return;
  }
  std::vector<uint8_t> bytes = to_srgb8_straight(rgba);
  draw_frame_annotations(Rgba8View{bytes, image.width, image.height}, scene, run.range, field,
                         plan.label);
  write_png_rgba8(plan.files.png, image.width, image.height, bytes, 4, text);
}

}  // namespace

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
  const RunPlan run = plan_frames(scene, options);
  result.range = run.range;
  result.range_resolved = true;
  spdlog::info("{}", describe_plan(run.frames));
  // The source gets the whole movie's schedule, with every frame that needs no step (kept, or
  // outside the range) marked kSkippedFrame: it fetches nothing for those.
  std::vector<int64_t> fetch_schedule(options.schedule.size(), kSkippedFrame);
  for (const FramePlan& plan : run.frames)
    if (plan.decision != FrameDecision::keep)
      fetch_schedule[static_cast<size_t>(plan.frame)] = plan.step;
  source.set_schedule(fetch_schedule);

  Progress progress("frames", run.frames.size(), parse_progress_mode(options.progress));
  // The step the renderer holds, kept alive here: the renderer's acceleration data point into
  // its buffers. `renderer_ready` is false until set_step succeeded for it.
  AcquiredStep held;
  bool renderer_ready = false;
  for (const FramePlan& plan : run.frames) {
    FrameRecord record;
    record.frame = plan.frame;
    record.step = plan.step;
    record.time = plan.time;
    record.files = plan.files.list();
    record.digest = plan.digest;

    if (plan.decision == FrameDecision::keep) {
      record.status = FrameStatus::skipped;
      ++result.skipped;
      result.frames.push_back(std::move(record));
      progress.advance();
      continue;
    }
    record.reason = render_reason(plan);

    if (interrupts && interrupt_requested()) {
      result.interrupted_by = interrupt_signal();
      spdlog::warn(
          "interrupted (signal {}) before frame {}; the frames written are complete and a rerun "
          "keeps them",
          result.interrupted_by, plan.frame);
      break;
    }
    try {
      if (held.owner && held.step != record.step) {
        held = AcquiredStep{};  // let the source free it before the next step is read
        renderer_ready = false;
      }
      auto t0 = Clock::now();
      AcquiredStep step = source.acquire(plan.frame, record.step);
      record.bytes_read = step.bytes_read;
      record.cache = step.cache;
      record.time = step.time;
      record.load_ms = seconds_since(t0) * 1e3;

      t0 = Clock::now();
      if (!renderer_ready || step.owner != held.owner) {
        renderer_ready = false;  // a failed set_step must not leave a stale step behind
        held = step;
        renderer.set_step(step.view, step.device_view ? &*step.device_view : nullptr);
        renderer_ready = true;
      }
      FrameImage image = renderer.render(plan.camera, run.settings);
      record.render_ms = seconds_since(t0) * 1e3;
      record.render_stats = image.stats;
      if (image.stats.bound_hits > 0) {
        spdlog::warn(
            "frame {}: {} ray(s) stopped at a walk bound ({} walk(s); the image may miss "
            "parts of the volume there)",
            plan.frame, image.stats.bound_rays, image.stats.bound_hits);
      }
      HV_CHECK(image.width == plan.camera.width && image.height == plan.camera.height);

      t0 = Clock::now();
      write_frame(plan, image, scene, run, options.field);
      record.write_ms = seconds_since(t0) * 1e3;
      record.status = FrameStatus::rendered;
      ++result.rendered;
      spdlog::debug("frame {} (step {}, {}): load {:.1f} ms, render {:.1f} ms, write {:.1f} ms",
                    plan.frame, record.step, record.reason, record.load_ms, record.render_ms,
                    record.write_ms);
    } catch (const Error& e) {
      record.status = FrameStatus::failed;
      record.error = e.what();
      record.error_code = e.code();
      ++result.failed;
      spdlog::error("frame {} (step {}) failed: {}", plan.frame, record.step, e.what());
    } catch (const std::exception& e) {
      record.status = FrameStatus::failed;
      record.error = e.what();
      record.error_code = ExitCode::runtime;
      ++result.failed;
      spdlog::error("frame {} (step {}) failed: {}", plan.frame, record.step, e.what());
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
    json entry = {{"frame", f.frame},       {"step", f.step},
                  {"time", f.time},         {"status", frame_status_name(f.status)},
                  {"files", f.files},       {"bytes_read", f.bytes_read},
                  {"load_ms", f.load_ms},   {"render_ms", f.render_ms},
                  {"write_ms", f.write_ms}, {"digest", f.digest}};
    if (!f.reason.empty()) entry["reason"] = f.reason;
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
      {"movie_frames", options.schedule.size()},
      {"block",
       {{"first", options.frames ? options.frames->first : 0},
        {"count", options.frames ? options.frames->count() : int64_t(options.schedule.size())}}},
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
