#include "stream/step_priority.h"

#include <algorithm>

#include "core/error.h"

namespace hv {

StepPriority StepPriority::for_schedule(std::vector<int64_t> schedule, int64_t step_count) {
  StepPriority priority;
  priority.step_count_ = step_count;
  priority.uses_.resize(static_cast<size_t>(std::max<int64_t>(step_count, 0)));
  for (size_t frame = 0; frame < schedule.size(); ++frame) {
    const int64_t step = schedule[frame];
    if (step == kSkippedFrame) continue;
    if (step < 0 || step >= step_count) {
      fail(ExitCode::usage, "frame {} asks for step {}, but the store has steps 0 to {}", frame,
           step, step_count - 1);
    }
    priority.uses_[static_cast<size_t>(step)].push_back(static_cast<int64_t>(frame));
  }
  priority.schedule_ = std::move(schedule);
  return priority;
}

StepPriority StepPriority::nearest_first(int64_t step_count) {
  StepPriority priority;
  priority.step_count_ = step_count;
  return priority;
}

int64_t StepPriority::step_of_frame(int64_t frame) const {
  HV_CHECK(frame >= 0 && frame < frame_count());
  return schedule_[static_cast<size_t>(frame)];
}

uint64_t StepPriority::urgency(int64_t step, int64_t position) const {
  if (step < 0 || step >= step_count_) return kNeverNeeded;
  if (has_schedule()) {
    const auto& frames = uses_[static_cast<size_t>(step)];
    const auto next = std::lower_bound(frames.begin(), frames.end(), position);
    if (next == frames.end()) return kNeverNeeded;
    return static_cast<uint64_t>(*next - position);
  }
  // Rank in the sequence c, c+1, c-1, c+2, c-2, ...: distance d ahead is 2d-1, behind is 2d.
  const int64_t distance = step - position;
  if (distance == 0) return 0;
  return distance > 0 ? static_cast<uint64_t>(2 * distance - 1)
                      : static_cast<uint64_t>(-2 * distance);
}

void StepPriority::for_each_in_order(int64_t position,
                                     const std::function<bool(int64_t)>& visit) const {
  if (has_schedule()) {
    std::vector<char> seen(static_cast<size_t>(step_count_), 0);
    for (int64_t frame = std::max<int64_t>(position, 0); frame < frame_count(); ++frame) {
      const int64_t step = schedule_[static_cast<size_t>(frame)];
      if (step == kSkippedFrame || seen[static_cast<size_t>(step)]) continue;
      seen[static_cast<size_t>(step)] = 1;
      if (!visit(step)) return;
    }
    return;
  }
  const int64_t current = std::clamp<int64_t>(position, 0, std::max<int64_t>(step_count_ - 1, 0));
  if (step_count_ <= 0) return;
  if (!visit(current)) return;
  for (int64_t distance = 1; distance < step_count_; ++distance) {
    const int64_t ahead = current + distance;
    const int64_t behind = current - distance;
    if (ahead >= step_count_ && behind < 0) return;
    if (ahead < step_count_ && !visit(ahead)) return;
    if (behind >= 0 && !visit(behind)) return;
  }
}

}  // namespace hv
