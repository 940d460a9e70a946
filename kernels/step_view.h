// StepView: one preprocessed time step as the ray code sees it (DESIGN.md decision 2).
// Trivially copyable structs of spans and counts, identical on host and device; the owners
// (store/host_step.h on the host, device buffers in the CUDA backend) live outside kernels/.
#pragma once

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "core/hostdev.h"
#include "core/math.h"
#include "core/span.h"

namespace hv {

// A tetrahedron's vertex ids. Positive orientation: dot(cross(v1-v0, v2-v0), v3-v0) > 0.
struct Tet {
  int32_t v[4];
};
static_assert(sizeof(Tet) == 16);

// The tetrahedron across each face; face i is opposite vertex i; -1 on the block boundary.
// Connectivity is per block: a neighbour is never in another block (decision 5).
struct TetNeighbors {
  int32_t n[4];
};
static_assert(sizeof(TetNeighbors) == 16);

// A boundary face of the near-body grid, counter-clockwise seen from outside (its normal
// (v1-v0)x(v2-v0) points out of the mesh), with the tetrahedron it belongs to.
struct BoundaryTriangle {
  int32_t v[3];
  int32_t tet;
};
static_assert(sizeof(BoundaryTriangle) == 16);

// Hybrid KD-tree node, 12 bytes as in the paper (decision 7). Layout (offset, size):
//   0  4  split            split plane position (world units); unused in leaves
//   4  4  axis_and_patch   bits 0-1 split axis 0..2, 3 = leaf; bits 2-31 the AMR patch id
//   8  4  child_or_tet     inner: index of the left child (the right child follows it);
//                          leaf: a tetrahedron inside the leaf to start cell location, or -1
// The tree is one array with the root at index 0.
struct KdNode {
  float split;
  uint32_t axis_and_patch;
  int32_t child_or_tet;

  static constexpr uint32_t kLeaf = 3;
  static constexpr uint32_t kNoPatch = (1u << 30) - 1;

  HV_HOST_DEVICE constexpr uint32_t axis() const { return axis_and_patch & 3u; }
  HV_HOST_DEVICE constexpr bool is_leaf() const { return axis() == kLeaf; }
  HV_HOST_DEVICE constexpr uint32_t patch_id() const { return axis_and_patch >> 2; }
  HV_HOST_DEVICE static constexpr uint32_t pack(uint32_t axis, uint32_t patch) {
    return (patch << 2) | (axis & 3u);
  }
};
static_assert(sizeof(KdNode) == 12);
static_assert(offsetof(KdNode, split) == 0);
static_assert(offsetof(KdNode, axis_and_patch) == 4);
static_assert(offsetof(KdNode, child_or_tet) == 8);

// One AMR patch as a grid of samples, ghost layers included. Sample (i, j, k) lies at
// origin + (i, j, k) * spacing and is amr_values[sample_offset + i + dims[0] * (j + dims[1] * k)].
// `bounds` is the world box of the patch's own cells (what the KD-tree leaf points at). Stored
// as is in the store's amr_patches section (72 bytes; docs/store-format.md).
struct AmrPatchView {
  Vec3f origin;
  Vec3f spacing;
  Box3f bounds;
  int32_t dims[3];
  int32_t level;
  uint64_t sample_offset;
};
static_assert(std::is_trivially_copyable_v<AmrPatchView>);
static_assert(sizeof(AmrPatchView) == 72);

// Bricks for empty-space skipping: each AMR patch's cells are grouped in bricks of
// kAmrBrickCells^3 (fewer at the patch's far sides), x fastest; brick b along an axis holds the
// samples b * kAmrBrickCells .. (b + 1) * kAmrBrickCells (the last one: to the grid's end), so a
// sample on a side belongs to both bricks. AmrRange is the range of a brick's samples: every
// trilinear value inside it lies in [lo, hi] (a brick holding a non-finite sample has
// lo = -inf, hi = +inf). kernels/amr_sample.h (amr_brick_at) finds a position's brick;
// store/host_step.h (make_amr_bricks) makes them.
constexpr int32_t kAmrBrickCells = 4;

// Bricks along an axis of `samples` samples.
HV_HOST_DEVICE constexpr int32_t amr_bricks_along(int32_t samples) {
  return samples > 1 ? (samples - 1 + kAmrBrickCells - 1) / kAmrBrickCells : 1;
}

struct AmrRange {
  float lo, hi;
};
static_assert(sizeof(AmrRange) == 8);

// The arrays of a step, in layout order, as X(name, element type). This list is the only one:
// StepView's spans, StepArrays' vectors (a step built in code), the packed layout of a HostStep
// (lib/store/host_step.h: one buffer valid in host memory and, copied whole, on the device) and
// every copy between them are generated from it. A new array of a step is one line here (plus
// the code that fills and reads it; docs/layout.md shows an example).
//   vertices          near-body grid: all blocks' vertices, world coordinates
//   tets              all blocks' tetrahedra in one list (global vertex ids)
//   neighbors         the tetrahedron across each face (global ids, -1 on a block boundary)
//   tet_block         block id per tetrahedron
//   vertex_values     the rendered field at each vertex
//   vertex_gradients  its gradient at each vertex; empty when shading is off
//   boundary          boundary triangles of every block (multi-pass peels them)
//   patches           off-body grid: the AMR patches
//   amr_values        their samples (AmrPatchView::sample_offset indexes them)
//   kd_nodes          the hybrid KD-tree (stage 1, and stage 2 when the scene needs it)
//   brick_starts      per patch, its first brick in brick_ranges (empty: no bricks, no skipping)
//   brick_ranges      value range per brick of kAmrBrickCells^3 cells (empty-space skipping)
#define HV_STEP_ARRAYS(X)       \
  X(vertices, Vec3f)            \
  X(tets, Tet)                  \
  X(neighbors, TetNeighbors)    \
  X(tet_block, int32_t)         \
  X(vertex_values, float)       \
  X(vertex_gradients, Vec3f)    \
  X(boundary, BoundaryTriangle) \
  X(patches, AmrPatchView)      \
  X(amr_values, float)          \
  X(kd_nodes, KdNode)           \
  X(brick_starts, uint32_t)     \
  X(brick_ranges, AmrRange)

// Each array's index in the list (step_array::tets == 1), for tables indexed by array.
namespace step_array {
#define HV_STEP_ARRAY_INDEX(name, type) name,
enum Index : int { HV_STEP_ARRAYS(HV_STEP_ARRAY_INDEX) kCount };
#undef HV_STEP_ARRAY_INDEX
}  // namespace step_array
inline constexpr int kStepArrayCount = step_array::kCount;

// What a step holds besides its arrays.
struct StepScalars {
  Box3f domain;
  float value_min = 0.0f;  // range of the rendered field over the step (finite values)
  float value_max = 0.0f;
  int32_t block_count = 0;
};

struct StepView : StepScalars {
#define HV_STEP_VIEW_SPAN(name, type) Span<const type> name;
  HV_STEP_ARRAYS(HV_STEP_VIEW_SPAN)
#undef HV_STEP_VIEW_SPAN
  HV_HOST_DEVICE bool has_near_body() const {
    return !tets.empty();
  }
  HV_HOST_DEVICE bool has_amr() const {
    return !patches.empty();
  }
};
static_assert(std::is_trivially_copyable_v<StepView>);

// Calls visit(index, array) for every array of `step` in layout order, where `step` is anything
// with a member per array of HV_STEP_ARRAYS (StepView, StepArrays, MutableStepView).
template <typename Step, typename Visit>
constexpr void for_each_step_array(Step& step, Visit&& visit) {
  int index = 0;
#define HV_STEP_VISIT(name, type) visit(index++, step.name);
  HV_STEP_ARRAYS(HV_STEP_VISIT)
#undef HV_STEP_VISIT
}

}  // namespace hv
