// What the preprocessor produces for one time step and the store holds: per block the
// tetrahedral geometry (block-local ids), per variable the vertex values, gradients and AMR
// samples, and the two KD-tree stages. The store writer encodes it (base + delta), the reader
// decodes it, and assemble_host_step() turns it into the HostStep the renderer sees, so the
// preprocessor and the reader hand out the same thing by construction.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/math.h"
#include "kdtree/kd_build.h"
#include "kernels/step_view.h"
#include "mesh/hybrid_step.h"
#include "mesh/warped_cells.h"
#include "store/host_step.h"

namespace hv {

// How a block's positions relate to the base (step 0) positions.
enum class PositionMode : uint8_t { same = 0, rigid = 1, explicit_positions = 2 };
const char* position_mode_name(PositionMode mode);  // "same", "rigid", "explicit"
// How a block's topology is stored: a delta against the base block, or whole.
enum class TopologyMode : uint8_t { delta = 0, full = 1 };

// A rigid motion p' = rotation * p + translation, applied in double precision and rounded to
// float (apply_rigid in store/store_delta.h); rotation is row-major.
struct RigidTransform {
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  std::array<double, 3> translation{0, 0, 0};
};
static_assert(sizeof(RigidTransform) == 96);

struct StepBlock {
  std::string name;
  std::vector<Vec3f> positions;            // world coordinates, source then Steiner points
  std::vector<Tet> tets;                   // block-local vertex ids, positive orientation
  std::vector<TetNeighbors> neighbors;     // block-local tet ids, -1 on the block boundary
  std::vector<BoundaryTriangle> boundary;  // block-local vertex and tet ids
  uint64_t source_point_count = 0;         // positions before the Steiner points
  // Cells before tetrahedralization, by VTK type (tet 10, hex 12, wedge 13, pyramid 14); for
  // hv-inspect. Index = VTK type id, 0..15.
  std::array<uint64_t, 16> cell_type_counts{};
  // Filled by the delta stage of the preprocessor (how the writer will store this block).
  PositionMode position_mode = PositionMode::explicit_positions;
  RigidTransform transform;     // valid when position_mode is rigid
  double rigid_residual = 0.0;  // max distance of the fit to the source positions
  // The motion the input declared for the block (preprocessing only; not stored): a later
  // step's transform is its declared motion relative to the base's.
  std::optional<DeclaredMotion> declared_motion;
  WarpedCellStats warped;  // what the tetrahedralization did with warped cells
};

struct StepVariable {
  std::vector<float> vertex_values;     // all blocks' vertices concatenated
  std::vector<Vec3f> vertex_gradients;  // same order; empty when not computed
  std::vector<AmrPatchView> patches;
  std::vector<float> amr_values;
  float value_min = 0.0f;  // over finite vertex and AMR values
  float value_max = 0.0f;
};

// Counts the log and hv-inspect report for a step.
struct StepCounters {
  uint64_t flipped_cells = 0;
  uint64_t steiner_points = 0;
  uint64_t gradient_widened = 0;
  uint64_t gradient_fallbacks = 0;
  uint64_t cell_to_point_arrays = 0;
};

struct StepProduct {
  int64_t step = 0;          // index in the store
  int64_t source_index = 0;  // index in the source series
  double time = 0.0;
  std::vector<StepBlock> blocks;
  std::vector<StepVariable> variables;  // index-parallel to the store's variables
  KdStage1 kd_stage1;
  KdStage2 kd_stage2;
  Box3f domain;
  StepCounters counters;
};

// The parts of a step a reader needs (shared by StoreReader and the preprocessor).
struct StepNeeds {
  std::string field;
  bool gradients = false;
  bool kd_stage2 = true;
};

// Global ids: vertices and tets of block b follow those of blocks 0..b-1.
// `variable` indexes product.variables.
// The HostStep is filled in place (page-locked when asked: the GPU level copies it whole).
HostStep assemble_host_step(const StepProduct& product, size_t variable,
                            const std::string& field_name, bool gradients, bool kd_stage2,
                            bool page_locked = false);

// Min/max over the finite values of both grids (0, 0 when none is finite).
void compute_value_range(StepVariable& variable);

// Domain of a step: the KD stage-1 box extended by the near-body vertices.
Box3f step_domain(const StepProduct& product);

}  // namespace hv
