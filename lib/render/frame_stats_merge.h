// The --stats files of a movie rendered in shards (hv-render --shard I/N writes
// STATS.shard_000I_of_000N.json beside STATS) merged into one, as one run would have written
// it: the frames in order, the totals summed (wall_s the longest shard's, each shard's in
// "shards"), the failed frames listed. hv-render --merge-stats STATS runs it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/launcher.h"

namespace hv {

// "out/stats.json" and shard 2/4 -> "out/stats.shard_0002_of_0004.json".
std::string shard_stats_path(const std::string& path, const Shard& shard);

struct MergedStats {
  int64_t frames = 0, rendered = 0, skipped = 0, failed = 0;
  int64_t shards = 0;
  int exit_code = 0;  // as one run's: 0, 5 when some frames failed
};

// Finds the shards' files of `path`, checks that they are all there (one set of N, blocks
// that tile the movie, one scene and store), that every frame's files exist, and writes the
// merged file at `path` atomically. Error(usage) naming what is missing or inconsistent: a
// shard's file (rerun that shard), a frame file that is gone, shards of other runs.
MergedStats merge_frame_stats(const std::string& path);

}  // namespace hv
