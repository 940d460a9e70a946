// Hybrid KD-tree (paper section 5, Algorithm 1; node layout in kernels/step_view.h).
//  Stage 1 partitions the AMR domain into blocks of one resolution level: each leaf points at
//  the finest patch there. Stage 2 subdivides the stage-1 leaves that overlap the near-body
//  grid, by tetrahedron centroids, until fewer than `leaf_cells` remain; its leaves hold a start
//  tetrahedron for cell location.
// Stage 2 is stored apart so that a reader may load stage 1 alone (the multi-pass method):
// combine_kd_stages() replaces each grafted stage-1 leaf by its subtree root and appends the
// rest.
#pragma once

#include <cstdint>
#include <vector>

#include "core/math.h"
#include "core/span.h"
#include "kernels/step_view.h"
#include "mesh/hybrid_step.h"

namespace hv {

struct KdStage1 {
  std::vector<KdNode> nodes;  // a complete tree; leaves have child_or_tet = -1
  Box3f domain;  // the root's box: the bounding box of level 0 (with the near-body box, if given)
};
KdStage1 build_kd_stage1(const AmrHierarchy& amr);
// The same for a step whose near-body grid may reach beyond the AMR (or that has no AMR): the
// domain is the union of both boxes; the parts outside the AMR are leaves with kNoPatch.
KdStage1 build_kd_stage1(const AmrHierarchy& amr, const Box3f& near_body_bounds);

struct KdStage2 {
  std::vector<uint32_t> grafted_leaves;  // stage-1 leaf indices that stage 2 replaces
  std::vector<KdNode> grafted_roots;     // the node replacing each (index-parallel)
  std::vector<KdNode> nodes;             // appended after stage 1; child offsets are absolute
};
// `tets` index into `vertices` (all blocks concatenated, world coordinates). A tetrahedron
// belongs to the leaf its centroid descends to (left when below the split). A stage-1 leaf
// with no centroid that a tetrahedron's bounding box reaches into is grafted as a single leaf
// starting at the nearest such tetrahedron; one that none reaches keeps -1. Every other
// stage-2 leaf holds fewer than `leaf_cells` centroids (unless they coincide) and starts at
// the tetrahedron whose centroid is nearest its centre. Throws Error(usage) when
// leaf_cells < 2.
KdStage2 build_kd_stage2(const KdStage1& stage1, Span<const Vec3f> vertices, Span<const Tet> tets,
                         int leaf_cells);

std::vector<KdNode> combine_kd_stages(const KdStage1& stage1, const KdStage2& stage2);

}  // namespace hv
