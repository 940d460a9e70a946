// A store written by several processes at once (hv-preprocess --shard I/N, docs/cluster.md).
// Each shard writes the chunks of its block of steps (the shard of step 0 also base.chunk)
// and then its part record, DIR/shard_000I_of_000N.part: the manifest's entries of its steps,
// and the dataset summary every shard computes alike from step 0. The manifest is written by
// whoever finds that the parts cover every step: the last shard to finish, or
// `hv-preprocess --finalize`. No lock elects that writer (locks are unreliable on some shared
// filesystems): two shards finishing together both write the same manifest, each atomically
// (core/atomic_file.h), and the parts are removed after it, so the store is file for file the
// one a single process writes.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/launcher.h"
#include "store/manifest.h"

namespace hv {

std::string shard_part_name(const Shard& shard);  // "shard_0002_of_0004.part"
bool is_shard_part_name(const std::string& file_name);

// Writes the part of `shard` atomically: `manifest` with the entries of the shard's steps only
// (its `steps`), the base entry when the shard wrote base.chunk, `step_count` the store's.
void write_shard_part(const std::string& dir, const Shard& shard, const Manifest& manifest,
                      uint64_t step_count);

struct FinalizeResult {
  bool complete = false;  // the manifest is written (or was there and holds)
  uint64_t steps = 0;     // of the store
  uint64_t steps_done = 0;
  std::vector<int64_t> missing;          // store steps no part (and no manifest) lists
  std::vector<std::string> shards;       // the shards that should have written them, "1/4"
  std::string describe_missing() const;  // "steps 3-5 (shard 1/4), 9 (shard 3/4)"
};

// Reads the parts in `dir` (and the manifest there, for a store finished before with the same
// settings, from which a rerun shard's part is the newer word), and, when they cover every
// step, writes the manifest (StoreWriter::finish: every chunk checked to be in place with its
// size) and removes the parts. Parts of other settings than the others (fingerprints that
// differ) or that disagree about a step are Error(usage) naming the files; an unreadable part
// is Error(corrupt_store).
FinalizeResult finalize_sharded_store(const std::string& dir);

// Removes the parts in `dir` (a whole-store writer's cleanup once its manifest is written).
void remove_shard_parts(const std::string& dir);

}  // namespace hv
