#include "render/frame_plan.h"

#include <algorithm>
#include <filesystem>
#include <map>
#include <set>

#include <fmt/format.h>

#include "core/error.h"
#include "image/image_output.h"
#include "render/frame_digest.h"
#include "render/frame_range.h"

namespace hv {
namespace {

namespace fs = std::filesystem;

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// Whether the files of `plan` can be kept, and why not.
void check_existing(FramePlan& plan) {
  for (const std::string& path : plan.files.list()) {
    std::error_code ec;
    if (!fs::exists(path, ec)) {
      plan.decision = FrameDecision::missing;
      return;
    }
  }
  for (const std::string& path : plan.files.list()) {
    ImageText text;
    try {
      text = read_image_text(path);
    } catch (const std::exception& e) {
      plan.decision = FrameDecision::unreadable;
      plan.note = e.what();
      return;
    }
    const auto digest = text.find(kDigestKey);
    if (digest == text.end()) {
      plan.decision = FrameDecision::unmarked;
      return;
    }
    if (digest->second != plan.digest) {
      plan.decision = FrameDecision::changed;
      const auto recipe = text.find(kRecipeKey);
      const nlohmann::json before = recipe == text.end()
                                        ? nlohmann::json()
                                        : nlohmann::json::parse(recipe->second, nullptr, false);
      plan.changed = before.is_object() ? recipe_differences(before, plan.recipe)
                                        : std::vector<std::string>{"recipe"};
      if (plan.changed.empty()) plan.changed.push_back("recipe");  // same parts, other digest
      return;
    }
  }
  plan.decision = FrameDecision::keep;
}

}  // namespace

const char* frame_decision_name(FrameDecision decision) {
  switch (decision) {
    case FrameDecision::keep:
      return "keep";
    case FrameDecision::missing:
      return "missing";
    case FrameDecision::forced:
      return "forced";
    case FrameDecision::changed:
      return "changed";
    case FrameDecision::unmarked:
      return "unmarked";
    case FrameDecision::unreadable:
      return "unreadable";
  }
  return "?";
}

std::vector<std::string> FrameFiles::list() const {
  std::vector<std::string> files;
  for (const std::string& f : {exr, png})
    if (!f.empty()) files.push_back(f);
  return files;
}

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

RunPlan plan_frames(const Scene& scene, const FrameLoopOptions& options) {
  HV_CHECK_MSG(scene.transfer_function.range || options.data_range,
               "the transfer function's range must be known before the frames are planned");
  RunPlan run;
  run.range =
      resolve_range(scene.transfer_function, options.data_range.value_or(ScalarRange{0.0f, 1.0f}));
  run.settings = scene.render_settings(run.range, options.domain);
  run.framing = options.framing.value_or(options.domain);
  const float unit_distance = scene.unit_distance(options.domain);
  const int64_t frame_count = static_cast<int64_t>(options.schedule.size());
  const FrameRange range = options.frames.value_or(FrameRange::all(frame_count));
  HV_CHECK(range.count() == 0 || (range.first >= 0 && range.last < frame_count));
  for (int64_t frame = range.first; frame <= range.last; ++frame) {
    FramePlan plan;
    plan.frame = frame;
    plan.step = options.schedule[static_cast<size_t>(frame)];
    if (plan.step >= 0 && plan.step < static_cast<int64_t>(options.step_times.size()))
      plan.time = options.step_times[static_cast<size_t>(plan.step)];
    plan.files = frame_files(options, frame);
    plan.camera = scene.camera_view(frame, run.framing);
    if (!scene.annotations.label.empty())
      plan.label =
          format_frame_label(scene.annotations.label, plan.time, plan.step, frame, options.field);
    FrameRecipeInputs inputs;
    inputs.scene = &scene;
    inputs.camera = plan.camera;
    inputs.range = run.range;
    inputs.unit_distance = unit_distance;
    inputs.field = options.field;
    inputs.step = plan.step;
    inputs.label = plan.label;
    inputs.sources.store = options.store_identity;
    if (plan.step >= 0 && plan.step < static_cast<int64_t>(options.step_data.size()))
      inputs.sources.step_data = options.step_data[static_cast<size_t>(plan.step)];
    inputs.sources.renderer = options.renderer;
    plan.recipe = frame_recipe(inputs);
    plan.digest = recipe_digest(plan.recipe);
    if (options.force) {
      plan.decision = FrameDecision::forced;
    } else {
      check_existing(plan);
    }
    run.frames.push_back(std::move(plan));
  }
  return run;
}

std::string describe_plan(const std::vector<FramePlan>& frames) {
  if (frames.empty()) return "no frames";
  std::map<FrameDecision, int64_t> counts;
  std::set<std::string> changed;
  for (const FramePlan& p : frames) {
    ++counts[p.decision];
    changed.insert(p.changed.begin(), p.changed.end());
  }
  const int64_t kept = counts[FrameDecision::keep];
  const int64_t to_render = static_cast<int64_t>(frames.size()) - kept;
  std::string text =
      fmt::format("{} frames ({}): {} kept, {} to render", frames.size(),
                  format_frame_range({frames.front().frame, frames.back().frame}), kept, to_render);
  std::vector<std::string> why;
  if (counts[FrameDecision::missing] > 0)
    why.push_back(fmt::format("{} missing", counts[FrameDecision::missing]));
  if (counts[FrameDecision::forced] > 0)
    why.push_back(fmt::format("{} forced (--force)", counts[FrameDecision::forced]));
  if (counts[FrameDecision::changed] > 0) {
    std::string parts;
    for (const std::string& c : changed) parts += (parts.empty() ? "" : ", ") + c;
    why.push_back(
        fmt::format("{} made with other settings ({})", counts[FrameDecision::changed], parts));
  }
  if (counts[FrameDecision::unmarked] > 0)
    why.push_back(fmt::format("{} without a digest (made before frames carried one)",
                              counts[FrameDecision::unmarked]));
  if (counts[FrameDecision::unreadable] > 0)
    why.push_back(fmt::format("{} unreadable", counts[FrameDecision::unreadable]));
  for (size_t i = 0; i < why.size(); ++i) text += (i == 0 ? ": " : ", ") + why[i];
  return text;
}

}  // namespace hv
