// Section payloads of the store, both directions in one place so that they stay in step
// (layouts in docs/store-format.md). Encoders build chunks from StepProducts; decoders check
// every count against the payload and name the file and section on damage.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "store/chunk_io.h"
#include "store/store_delta.h"
#include "store/store_types.h"
#include "store/value_histogram.h"

namespace hv {

// What the summary section of a step chunk says about the step (read without the bulk data).
struct StepSummaryBlock {
  std::string name;
  uint64_t vertices = 0;
  uint64_t source_points = 0;
  uint64_t tets = 0;
  uint64_t boundary_triangles = 0;
  PositionMode position_mode = PositionMode::explicit_positions;
  TopologyMode topology_mode = TopologyMode::full;
  RigidTransform transform;
  double rigid_residual = 0.0;
  uint64_t removed_tets = 0;  // delta sizes (0 for a full topology)
  uint64_t added_tets = 0;
  uint64_t neighbor_changes = 0;
  std::array<uint64_t, 16> cell_type_counts{};
  WarpedCellStats warped;  // zeros in stores written before hv split warped cells
};

struct StepSummaryVariable {
  float value_min = 0.0f;
  float value_max = 0.0f;
  bool has_gradients = false;
  uint64_t amr_samples = 0;
  ValueHistogram histogram;  // over [value_min, value_max]; empty in older stores
};

struct StepSummary {
  int64_t step = 0;
  int64_t source_index = 0;
  double time = 0.0;
  std::vector<StepSummaryBlock> blocks;
  std::vector<StepSummaryVariable> variables;
  Box3f domain;
  StepCounters counters;
  uint64_t kd_stage1_nodes = 0;
  uint64_t kd_stage2_nodes = 0;
  uint64_t amr_patches = 0;
};

// The base chunk: step 0's positions and topology of every block.
ChunkBuilder encode_base_chunk(const StepProduct& base, uint64_t fingerprint, Codec codec);
// A step chunk: its delta against `base`, per-variable data (gradients where computed), the
// KD-tree stages.
ChunkBuilder encode_step_chunk(const StepProduct& step, const StepProduct& base,
                               uint64_t fingerprint, Codec codec);

// The base product: blocks with positions and topology only.
StepProduct decode_base(const ChunkFile& chunk, SectionTiming* timing = nullptr);

StepSummary decode_summary(const ChunkFile& chunk, size_t variable_count,
                           SectionTiming* timing = nullptr);

// Blocks (positions and topology) of a step rebuilt against the base.
std::vector<StepBlock> decode_blocks(const ChunkFile& chunk, const StepProduct& base,
                                     const StepSummary& summary, SectionTiming* timing = nullptr);

// One variable's data; gradients only when asked (and stored).
StepVariable decode_variable(const ChunkFile& chunk, uint32_t variable, uint64_t vertex_count,
                             bool gradients, SectionTiming* timing = nullptr);

void decode_kd(const ChunkFile& chunk, bool stage2, KdStage1& stage1, KdStage2& stage2_out,
               SectionTiming* timing = nullptr);

}  // namespace hv
