// hv-render --dry-run and --movie: what a run would do, and the movie after it.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "core/parse.h"
#include "render/frame_plan.h"
#include "render/scene_toml.h"
#include "render_command.h"

namespace hv {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

// "frames 0-7: steps 0-7" for each run where frame and step advance together (or the step
// holds), so that a wrapped or clamped movie reads in a few lines.
std::string schedule_lines(const std::vector<int64_t>& schedule, const std::string& prefix) {
  std::string out;
  size_t start = 0;
  while (start < schedule.size()) {
    const int64_t delta = start + 1 < schedule.size() ? schedule[start + 1] - schedule[start] : 1;
    const bool run = delta == 0 || delta == 1;
    size_t end = start;
    while (run && end + 1 < schedule.size() && schedule[end + 1] - schedule[end] == delta) ++end;
    const auto frames =
        end > start ? fmt::format("frames {}-{}", start, end) : fmt::format("frame {}", start);
    const auto steps = end == start ? fmt::format("step {}", schedule[start])
                       : delta == 0 ? fmt::format("step {} held", schedule[start])
                                    : fmt::format("steps {}-{}", schedule[start], schedule[end]);
    out += prefix + frames + ": " + steps + "\n";
    start = end + 1;
  }
  return out;
}

}  // namespace

int print_dry_run(const Scene& scene, const FrameLoopOptions& loop, const StoreReader& reader,
                  const StepNeeds& needs, FrameRenderer& renderer) {
  const RunPlan run = plan_frames(scene, loop);
  ResolvedScene resolved;
  resolved.field = loop.field;
  resolved.base_pose = scene.camera.base_pose(run.framing);
  resolved.range = run.range;
  resolved.unit_distance = scene.unit_distance(loop.domain);
  std::string out = scene_to_toml(scene, resolved);

  const int64_t frame_count = static_cast<int64_t>(loop.schedule.size());
  out += fmt::format("\n# movie: {} frames at {} fps ({:.2f} s), {} of them rendered now ({})\n",
                     frame_count, scene.frame_rate, double(frame_count) / scene.frame_rate,
                     run.frames.size(), format_frame_range(*loop.frames));
  out += "# output frame -> store step:\n";
  out += schedule_lines(loop.schedule, "#   ");
  out += "# " + describe_plan(run.frames) + "\n";

  // The reads of the frames to render: a step is read again only after another one (the
  // cache may keep more, so this is an upper bound).
  uint64_t bytes = 0;
  int64_t reads = 0, previous = -1, first_to_render = -1;
  std::string per_step;
  for (const FramePlan& plan : run.frames) {
    if (plan.decision == FrameDecision::keep) continue;
    if (first_to_render < 0) first_to_render = plan.frame;
    if (plan.step == previous) continue;
    previous = plan.step;
    const uint64_t step_bytes = reader.step_read_bytes(static_cast<size_t>(plan.step), needs);
    bytes += step_bytes;
    ++reads;
    if (reads <= 12)
      per_step += fmt::format("{}step {} {}", per_step.empty() ? "" : ", ", plan.step,
                              format_bytes(step_bytes));
  }
  if (reads > 12) per_step += ", ...";
  out += fmt::format("# reads: {} steps, {} in all{}{}\n", reads, format_bytes(bytes),
                     reads > 0 ? ": " : "", per_step);

  if (first_to_render >= 0) {
    // A sixteenth of the pixels of the first frame to render, timed here, scaled up.
    const FramePlan& plan =
        run.frames[static_cast<size_t>(first_to_render - run.frames.front().frame)];
    auto t0 = Clock::now();
    const HostStep step = reader.read_step(static_cast<size_t>(plan.step), needs);
    const double load_s = seconds_since(t0);
    Scene small = scene;
    small.width = std::max(8, scene.width / 4);
    small.height = std::max(8, scene.height / 4);
    const CameraView camera = small.camera_view(plan.frame, run.framing);
    renderer.set_step(step.view(), nullptr);
    t0 = Clock::now();
    renderer.render(camera, run.settings);
    const double sample_s = seconds_since(t0);
    const double pixels_scale =
        double(scene.width) * scene.height / (double(small.width) * small.height);
    const int64_t to_render = static_cast<int64_t>(
        std::count_if(run.frames.begin(), run.frames.end(),
                      [](const FramePlan& p) { return p.decision != FrameDecision::keep; }));
    const double frame_s = sample_s * pixels_scale;
    out += fmt::format(
        "# estimate: {:.2f} s a frame (a {}x{} render of frame {} took {:.3f} s here), {:.1f} s "
        "for {} frames, plus {:.1f} s for {} step reads ({:.2f} s each)\n",
        frame_s, small.width, small.height, plan.frame, sample_s, frame_s * double(to_render),
        to_render, load_s * double(reads), reads, load_s);
  }
  std::fputs(out.c_str(), stdout);
  return 0;
}

int finish_movie(const MovieJob& movie, int64_t frame_count) {
  std::vector<int64_t> missing;
  for (int64_t frame = 0; frame < frame_count; ++frame)
    if (!fs::exists(format_frame_path(movie.frame_pattern, frame))) missing.push_back(frame);
  if (!missing.empty()) {
    spdlog::warn(
        "--movie {}: not made: {} of the movie's {} frames are not there yet (first: "
        "{}); render them (--frames) and run again with --movie",
        movie.output, missing.size(), frame_count, missing.front());
    return 0;
  }
  MovieJob job = movie;
  job.frame_count = frame_count;
  const auto start = Clock::now();
  make_movie(job);
  spdlog::info("movie: {} ({} frames at {} fps) in {:.1f} s", job.output, frame_count,
               job.frame_rate, seconds_since(start));
  return 0;
}

}  // namespace hv
