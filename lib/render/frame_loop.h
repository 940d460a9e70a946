// The batch frame loop of hv-render: for each output frame of the range asked for, get its
// step, render it with the scene's settings and the frame's camera, and write the frame (EXR
// and/or PNG, with its recipe and digest, render/frame_digest.h), keeping existing frames whose
// digest matches (render/frame_plan.h) unless forced. A frame that fails (its step cannot be read,
// rendering throws, the file cannot be written) is recorded with its message and the loop goes on;
// the result says which frames failed, and --stats JSON lists them (exit 5, DESIGN.md
// "Interfaces").
//
// Two small interfaces keep the loop independent of where steps and pixels come from:
// FrameStepSource (direct reads from the store, or the cache hierarchy, which takes the whole
// schedule up front so that it can prefetch exactly what comes next) and FrameRenderer
// (render/renderer.h: the Renderer on either backend, or a test's fake).
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/interrupt.h"
#include "core/launcher.h"
#include "render/frame_range.h"
#include "render/renderer.h"
#include "render/scene.h"
#include "store/host_step.h"
#include "stream/step_cache.h"

namespace hv {

// A step in use by the loop: its view stays valid while `owner` lives.
struct AcquiredStep {
  int64_t step = -1;
  double time = 0.0;
  StepView view;                        // host memory
  std::optional<StepView> device_view;  // the same step in GPU memory (the cache's L1)
  std::shared_ptr<const void> owner;
  uint64_t bytes_read = 0;  // read from the store for this acquire (0: already resident)
  double load_s = 0.0;      // time spent getting the step (reading or waiting)
  // From the cache hierarchy: where the step came from, the wait, the load's stage times.
  std::optional<StepLoadStats> cache;
};

class FrameStepSource {
 public:
  virtual ~FrameStepSource() = default;
  // Called once before the loop: output frame i shows step schedule[i], or nothing is needed
  // for it (its files exist) when schedule[i] is kSkippedFrame (-1, stream/step_priority.h).
  virtual void set_schedule(const std::vector<int64_t>& schedule) { (void)schedule; }
  // The step of output frame `frame` (schedule[frame] == step). Throws hv::Error when the step
  // cannot be read; the loop records that frame as failed and goes on.
  virtual AcquiredStep acquire(int64_t frame, int64_t step) = 0;
};

// Reads each step through `load` when the frame's step differs from the one held (so that a
// run of frames on one step, as with clamp, reads it once). No prefetch.
class DirectStepSource final : public FrameStepSource {
 public:
  // Reads step `step`; adds the bytes it read to `bytes_read`. Throws hv::Error on failure.
  using Loader = std::function<HostStep(int64_t step, uint64_t& bytes_read)>;
  explicit DirectStepSource(Loader load) : load_(std::move(load)) {}
  AcquiredStep acquire(int64_t frame, int64_t step) override;

 private:
  Loader load_;
  std::shared_ptr<const HostStep> held_;
};

// "frames/f.%04d.exr" with one printf integer conversion (%d, %4d, %04d; %% is a literal %).
// Throws hv::Error(usage) naming the pattern when it has none or more than one.
std::string format_frame_path(const std::string& pattern, int64_t index);
void check_frame_pattern(const std::string& pattern);

// Output frame i shows steps[i mod n] (wrap) or steps[min(i, n - 1)] (clamp), for
// frame_count frames (0: one per listed step).
std::vector<int64_t> make_schedule(const std::vector<int64_t>& steps, int64_t frame_count,
                                   StepMode mode);

struct FrameLoopOptions {
  std::string output_pattern;     // ends in .exr (EXR, plus PNG with `png`) or .png (PNG only)
  bool png = false;               // with an .exr pattern: a PNG beside each EXR
  bool force = false;             // overwrite existing frames
  std::vector<int64_t> schedule;  // the movie: output frame i shows step schedule[i]
  // The output frames rendered now (hv-render --frames, and a shard's block of them); unset:
  // all. Frame numbers, cameras and files stay those of the whole movie, so ranges rendered
  // apart give the frames of one run.
  std::optional<FrameRange> frames;
  std::vector<double> step_times;  // the solver time of every store step (metadata)
  Box3f domain;                    // the data's domain: unit distance, and the default framing
  std::optional<Box3f> framing;    // the box the automatic camera frames; unset: `domain`
  std::string field;               // the variable rendered
  // The automatic colour range when the scene names none (hv-render: percentiles of the
  // store's values). One of the two must be known before the loop starts.
  std::optional<ScalarRange> data_range;
  // What identifies the data in each frame's recipe: the store, and per store step its data
  // (the chunk's checksum); and the renderer with its options.
  std::string store_identity;
  std::vector<std::string> step_data;
  std::string renderer = "cpu";
  std::string progress = "auto";  // auto | always | never
  // SIGINT/SIGTERM stop the loop between frames (every finished frame complete, no partial
  // file) instead of ending the process; the handlers are put back afterwards.
  bool handle_interrupts = true;
};

enum class FrameStatus { rendered, skipped, failed };
const char* frame_status_name(FrameStatus status);

struct FrameRecord {
  int64_t frame = 0;
  int64_t step = -1;
  double time = 0.0;
  FrameStatus status = FrameStatus::rendered;
  std::string error;  // failed frames: the message
  ExitCode error_code = ExitCode::ok;
  std::vector<std::string> files;  // written (rendered) or kept (skipped)
  std::string digest;              // the recipe's (render/frame_digest.h)
  std::string reason;              // why it was rendered ("missing", "changed: image.size")
  uint64_t bytes_read = 0;
  double load_ms = 0.0, render_ms = 0.0, write_ms = 0.0;
  FrameStats render_stats;
  std::optional<StepLoadStats> cache;  // with the cache hierarchy as the step source
};

struct FrameLoopResult {
  std::vector<FrameRecord> frames;  // the frames of the range, in order
  ScalarRange range;                // the transfer function's range, held for the whole run
  bool range_resolved = false;
  int64_t rendered = 0, skipped = 0, failed = 0;
  double total_s = 0.0;
  int interrupted_by = 0;  // the signal that stopped the loop early (frames after it absent)

  // 130/143 when a signal stopped the run (core/interrupt.h); else 0 when nothing failed, 5
  // (partial) when some frames failed and others are there, the first failure's code when no
  // frame could be produced.
  ExitCode exit_code() const;
};

FrameLoopResult run_frame_loop(const Scene& scene, const FrameLoopOptions& options,
                               FrameStepSource& source, FrameRenderer& renderer);

// The --stats JSON (written to a temporary name and renamed): the run's settings, one entry
// per frame with its step, status, times, bytes read and renderer counters, the totals and the
// list of failed frames.
void write_frame_stats(const std::string& path, const Scene& scene, const FrameLoopOptions& options,
                       const FrameLoopResult& result, const std::string& store);

}  // namespace hv
