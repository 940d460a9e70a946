// Per-block deltas against the base (step 0) block: rigid-motion detection, the canonical
// order that keeps a delta small, and the lossless delta itself (encode and apply).
//
// A step's block is stored as: its positions (same as base | a rigid transform of the base
// positions | explicit floats) and its topology, either whole or as a delta:
//   tets       = base tets minus `removed_tets` (in base order), then `added_tets`;
//   neighbours = base neighbours renumbered through that map (a removed tet becomes -1),
//                -1 for added tets, then `neighbor_changes` applied;
//   boundary   = base boundary minus `removed_boundary` (tet ids renumbered), then
//                `added_boundary`.
// compute_block_delta() checks the structure and falls back to storing the whole topology
// whenever the step is not of that form, so the delta is always exact.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/math.h"
#include "store/store_types.h"

namespace hv {

std::vector<Vec3f> apply_rigid(const RigidTransform& transform, const std::vector<Vec3f>& base);

// The motion from the base's coordinates to the step's when both are declared motions of the
// same reference coordinates: step * inverse(base).
RigidTransform relative_motion(const DeclaredMotion& base, const DeclaredMotion& step);

struct RigidFit {
  RigidTransform transform;
  double residual = 0.0;  // max |R b + t - p| over the points
};
// Least-squares rigid motion from `base` to `target` (Horn's quaternion method).
RigidFit fit_rigid(const std::vector<Vec3f>& base, const std::vector<Vec3d>& target);

// The tolerance below which a fit counts as rigid: `relative` times the larger of the points'
// bounding-box diagonal and their largest coordinate (float positions are no more exact).
double rigid_tolerance(const std::vector<Vec3d>& points, double relative);

// Orders a step's tets as base order for the tets also in the base, then the others in step
// order: `order` names step indices in their new order, and `base_of` gives, for each tet in
// the new order, the index of the equal base tet or -1 (update_connectivity's `previous`).
struct CanonicalTetOrder {
  std::vector<uint32_t> order;
  std::vector<int64_t> base_of;
};
CanonicalTetOrder canonical_tet_order(const std::vector<Tet>& base_tets,
                                      const std::vector<Tet>& step_tets);
// The same for boundary triangles, once the tets are in canonical order (`tet_base_of` from
// canonical_tet_order).
std::vector<uint32_t> canonical_boundary_order(const StepBlock& base,
                                               const std::vector<int64_t>& tet_base_of,
                                               const std::vector<BoundaryTriangle>& step_boundary);

struct NeighborChange {
  int32_t tet;
  int32_t face;
  int32_t value;
};
static_assert(sizeof(NeighborChange) == 12);

struct BlockDelta {
  PositionMode position_mode = PositionMode::explicit_positions;
  RigidTransform transform;
  std::vector<Vec3f> positions;  // explicit positions only
  uint64_t vertex_count = 0;
  uint64_t source_point_count = 0;

  TopologyMode topology_mode = TopologyMode::full;
  // delta mode
  std::vector<uint32_t> removed_tets;
  std::vector<Tet> added_tets;
  std::vector<NeighborChange> neighbor_changes;
  std::vector<uint32_t> removed_boundary;
  std::vector<BoundaryTriangle> added_boundary;
  // full mode
  std::vector<Tet> tets;
  std::vector<TetNeighbors> neighbors;
  std::vector<BoundaryTriangle> boundary;
};

// Exact: apply_block_delta(base, compute_block_delta(base, step)) reproduces step's
// positions, tets, neighbours and boundary bit for bit.
BlockDelta compute_block_delta(const StepBlock& base, const StepBlock& step);

// Rebuilds positions and topology into `out`; every index is checked first, damage is
// Error(corrupt_store) naming `where`.
void apply_block_delta(const StepBlock& base, const BlockDelta& delta, StepBlock& out,
                       const std::string& where);

// Structural checks of one block (ids in range, neighbour symmetry, boundary tets), as
// messages naming `where`; empty when sound. Shared by the reader and hv-inspect --verify.
std::vector<std::string> check_block(const StepBlock& block, const std::string& where);

}  // namespace hv
