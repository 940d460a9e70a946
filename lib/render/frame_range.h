// The output frames one hv-render run renders: a contiguous range [first, last] of the movie's
// frames (hv-render --frames A-B, as Blender's -s/-e). The movie itself is fixed by the scene
// and --steps, never by the range, so disjoint ranges rendered anywhere (a job array, a re-render
// of one bad frame, a later shard of --shard I/N) give frames identical to one whole run.
#pragma once

#include <cstdint>
#include <string>

namespace hv {

struct FrameRange {
  int64_t first = 0;
  int64_t last = -1;  // inclusive; last < first: empty

  int64_t count() const { return last >= first ? last - first + 1 : 0; }
  bool contains(int64_t frame) const { return frame >= first && frame <= last; }
  // The whole movie of `frame_count` frames.
  static FrameRange all(int64_t frame_count) { return {0, frame_count - 1}; }
  // (hv-render --shard I/N takes its block of a range with core/launcher.h's shard_block.)
};

// "A-B", "A" (one frame) or "A-" (A to the end), checked against a movie of `frame_count`
// frames. Throws hv::Error(usage) naming `flag` for anything else, a range past the end or one
// that runs backwards; a step list ("0-263:2", "1,4") is pointed at --steps.
FrameRange parse_frame_range(const std::string& text, int64_t frame_count,
                             const std::string& flag = "--frames");

std::string format_frame_range(const FrameRange& range);  // "3-5", "7", "none"

}  // namespace hv
