// Bounding-volume hierarchies over the near-body grid, built on the host once per step and
// traversed by kernels/bvh.h: one over the boundary triangles (multi-pass peeling), one over
// all tetrahedra (exact point location for the reference and for the camera's own cell).
#pragma once

#include <cstdint>
#include <vector>

#include "core/math.h"
#include "core/span.h"
#include "kernels/render_params.h"
#include "kernels/step_view.h"

namespace hv {

struct Bvh {
  std::vector<BvhNode> nodes;  // layout in kernels/render_params.h; empty for no items
  std::vector<int32_t> items;  // item ids, leaves refer to ranges of it
};

// Median split on the longest axis of the centroids; leaves hold at most kBvhLeafSize items.
// The tree depth stays below kernels/bvh.h's stack size for any item count below 2^40 (plus
// one level per group boundary). With groups (item i's group, non-decreasing in i), the top
// levels split between groups, so that every leaf and every inner node below them holds one
// group, and those inner nodes say which (count = -1 - group; render_params.h).
constexpr int kBvhLeafSize = 4;
Bvh build_bvh(const std::vector<Box3f>& boxes, const std::vector<int32_t>* groups = nullptr);

// Item i is boundary triangle i / tetrahedron i; boxes are padded by the kernels' tolerances.
// The tetrahedron BVH is grouped by block (kernels/block_select.h skips a block's subtree).
Bvh build_boundary_bvh(const StepView& step);
Bvh build_tet_bvh(const StepView& step);

// Per tetrahedron, 1 where the box of a tetrahedron of another block that beats it (the overlap
// rule, kernels/block_select.h) meets its own (RenderParams::tet_contested); empty for one block.
std::vector<uint8_t> contested_tets(const StepView& step, const Bvh& tet_bvh);

}  // namespace hv
