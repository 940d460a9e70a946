// The cache's priority rule (DESIGN.md decision 8, paper section 6.1), one object for both
// modes:
//  - batch: the frame schedule is known (frame f renders schedule[f]), so a step's urgency is
//    the number of frames until it is next used and steps are fetched in exactly the order the
//    frames need them;
//  - interactive: no schedule; the nearest step to the current one first, and of two equally
//    near the later one (playback usually runs forward).
// Eviction takes the resident step of greatest urgency value (needed furthest in the future,
// Belady's rule); a step the schedule never uses again has kNeverNeeded and goes first.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

namespace hv {

inline constexpr uint64_t kNeverNeeded = UINT64_MAX;
// A frame of the schedule that will not be rendered (its files exist already): nothing to fetch.
inline constexpr int64_t kSkippedFrame = -1;

class StepPriority {
 public:
  // Throws hv::Error(usage) when a scheduled step is outside [0, step_count) and not
  // kSkippedFrame.
  static StepPriority for_schedule(std::vector<int64_t> schedule, int64_t step_count);
  static StepPriority nearest_first(int64_t step_count);

  bool has_schedule() const { return !schedule_.empty(); }
  int64_t step_count() const { return step_count_; }
  int64_t frame_count() const { return static_cast<int64_t>(schedule_.size()); }
  int64_t step_of_frame(int64_t frame) const;

  // `position` is the current frame (batch) or the current step (interactive). Smaller means
  // needed sooner; equal values never occur for two different steps.
  uint64_t urgency(int64_t step, int64_t position) const;

  // Calls visit(step) for each distinct step in fetch order from `position` until visit
  // returns false or every step that will be needed has been visited.
  void for_each_in_order(int64_t position, const std::function<bool(int64_t)>& visit) const;

 private:
  int64_t step_count_ = 0;
  std::vector<int64_t> schedule_;           // step per frame (batch only)
  std::vector<std::vector<int64_t>> uses_;  // frames using each step, ascending
};

}  // namespace hv
