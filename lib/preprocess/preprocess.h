// The preprocessor (paper section 5): for each step of a series, import -> cell-to-point where
// needed -> tetrahedralize -> canonical order vs step 0 -> connectivity -> boundary ->
// rigid-motion detection -> gradients per variable -> AMR samples per variable -> KD stage 1
// and 2 -> delta vs step 0 -> chunk. Steps run in parallel with a bounded number in flight
// (memory), each step's blocks and variables in parallel on the same pool.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/launcher.h"
#include "core/progress.h"
#include "mesh/gradients.h"
#include "mesh/hybrid_step.h"
#include "preprocess/import_options.h"
#include "store/chunk_format.h"
#include "store/store_types.h"
#include "store/store_writer.h"

namespace hv {

struct PreprocessVariable {
  std::string name;
  Association near_body = Association::point;  // how the blocks hold it (cell data is moved)
  Association amr = Association::point;        // how the AMR patches hold it
  bool in_blocks = false;
  bool in_amr = false;
};

// What preprocess_step needs besides the step: the variables, settings, and the base.
struct StepSettings {
  std::vector<PreprocessVariable> variables;
  int kd_leaf_cells = 16;
  double rigid_relative_tolerance = 1e-6;
  bool gradients = true;
  bool strict_cells = false;  // refuse warped cells the rule cannot split (--strict-cells)
};

// Seconds per stage (summed over steps in a report); the columns of the paper's Table 2.
struct StageTimes {
  double import_s = 0, cell_to_point_s = 0, tetrahedralize_s = 0, connectivity_s = 0, rigid_s = 0,
         gradients_s = 0, amr_s = 0, kd_s = 0, write_s = 0;
  void add(const StageTimes& o);
  double total() const;
};

// One imported step preprocessed. `base` is the store's step 0 (null for step 0 itself): the
// step's tets and boundary are put in canonical order against it and a rigidly moved block
// gets the transformed base positions. `where` names the step in messages.
// `reuse` (optional) carries what later steps can reuse of the base besides its product: filled
// by step 0's call, read by the later steps' calls.
struct BaseReuse {
  std::vector<VertexAdjacency> adjacency;  // per block; a block that kept the base's tets shares it
};
StepProduct preprocess_step(const HybridStep& step, const StepSettings& settings,
                            const StepProduct* base, const std::string& where,
                            StageTimes* times = nullptr, BaseReuse* reuse = nullptr);

struct PreprocessOptions {
  std::string series_path;
  std::string output;
  std::string steps;  // index list ("0-263:1"); empty: all
  ImportOptions import;
  StepSettings settings;
  Codec codec = Codec::none;
  StoreOpenMode mode = StoreOpenMode::fresh;
  int steps_in_flight = 0;  // 0: min(threads, 3)
  ProgressMode progress = ProgressMode::never;
  // Called after each step chunk is renamed into place with the count so far (tests and the
  // tool's failure injection use it; an exception thrown here aborts the run like any other).
  std::function<void(uint64_t chunks_written)> after_chunk;
  std::string created_by = "hv-preprocess";
  // SIGINT/SIGTERM stop the run (core/interrupt.h): no step is started after the signal, the
  // steps in flight are finished and written, the run's temporaries removed, and the run
  // throws Error(130 or 143). The previous handlers come back afterwards.
  bool handle_interrupts = false;
  // One shard of the store (--shard I/N, core/launcher.h): the chunks of its block of steps,
  // base.chunk when the block holds step 0, and its part record; the shard that finds every
  // part there writes the manifest (store/store_shards.h). Every shard computes step 0 in
  // memory (the base its deltas need). 0 of 1: the whole store, as one process.
  Shard shard;
};

struct PreprocessReport {
  uint64_t steps = 0;          // this run's (a shard's block)
  uint64_t steps_written = 0;  // steps computed in this run
  uint64_t steps_kept = 0;     // verified chunks kept by --resume
  StageTimes times;            // summed over the computed steps
  double wall_s = 0;
  std::array<uint64_t, 16> section_bytes{};  // stored bytes per SectionKind, all step chunks
  uint64_t base_bytes = 0;
  uint64_t store_bytes = 0;
  StepCounters counters;          // summed
  bool manifest_written = false;  // a shard: it was the one that found every part and finished
};

// Steps to preprocess, wherever they come from: an importer (lib/import: the VTK series,
// preprocess_series) or a generator in memory (benchmarks on machines without VTK).
struct StepSource {
  std::string name;                   // the manifest's "source" and messages
  std::vector<int64_t> source_steps;  // the source indices to store, in store order
  std::vector<double> times;          // the time of each source index
  std::vector<PreprocessVariable> variables;
  nlohmann::json settings;  // what else decides the output (into the settings fingerprint)
  // Source step `index` (called from several threads at once); *flipped_cells gets the count
  // of cells the import re-oriented.
  std::function<HybridStep(int64_t index, uint64_t* flipped_cells)> read;
};

// The store of `source` (options.series_path, steps and import are not used; the settings'
// variables come from the source). Throws Error(invalid_input) naming the step for bad input,
// Error(usage) for an existing store without --force/--resume or one another writer holds
// (store/store_lock.h); on failure none of this run's temporary files is left, finished chunks
// stay for --resume, and no manifest is written. --resume keeps every chunk that verifies with
// the run's settings (base.chunk included) and the manifest of a complete store; a store made
// with other settings is refused (Error(usage)) rather than rewritten.
PreprocessReport preprocess_source(const StepSource& source, const PreprocessOptions& options);

}  // namespace hv
