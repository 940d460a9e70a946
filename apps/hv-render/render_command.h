// hv-render's command: its options, and the parts of the run kept out of main.cpp (the dry run
// and the movie).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "render/frame_loop.h"
#include "render/movie.h"
#include "render/scene.h"
#include "store/store_reader.h"

namespace hv {

struct RenderCommand {
  std::string store;
  std::string scene;
  std::string output;
  bool png = false;
  std::string steps;   // the store steps the movie shows
  std::string frames;  // the output frames rendered now
  std::vector<std::string> sets;
  std::string range;
  std::string movie;
  bool dry_run = false;
  bool preview = false;
  std::string method;
  std::string size;
  std::string field;
  std::string stats;
  bool force = false;
  std::string device = "cpu";
  std::string amr_storage;        // the backend's default when empty
  std::string multi_pass_launch;  // the backend's default when empty
  std::string host_cache;
  std::string gpu_cache;
  std::string shard;        // I/N; empty: from the launcher's variables, else all frames
  std::string merge_stats;  // --merge-stats: the shards' stats into this file, nothing rendered
};

// --dry-run: prints the resolved scene, the movie's schedule, what would be kept or rendered
// and why, the bytes the rendered frames read, and a time estimated from a small render of the
// first frame to render on this machine. Returns the exit code (0).
int print_dry_run(const Scene& scene, const FrameLoopOptions& loop, const StoreReader& reader,
                  const StepNeeds& needs, FrameRenderer& renderer);

// --movie after the frames: made when every frame of the movie is there as a PNG, else a
// warning names the missing ones. Returns the exit code.
int finish_movie(const MovieJob& movie, int64_t frame_count);

}  // namespace hv
