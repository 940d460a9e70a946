// Which near-body block is integrated where blocks overlap (issue 16; docs/geometry.md,
// "Overlapping blocks"). At a point covered by several blocks the finest one wins: the
// tetrahedron of smallest volume among those containing the point, ties to the lower block id.
// The rule is one strict order on tetrahedra (tet_beats), applied per point by the reference
// (locate_owner) and per stretch of ray by the cell walk of single- and multi-pass
// (first_take_over, called from walk_tets), so the methods agree and every point of an overlap
// is integrated once, from one block. The queries run over the tetrahedron BVH, whose inner nodes
// carry their block where the subtree holds one (lib/render/bvh_build.cpp), so a query skips
// its own block's subtree and any block the stretch of ray does not reach.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/bvh.h"
#include "kernels/render_params.h"
#include "kernels/step_view.h"
#include "kernels/tet_crossing.h"
#include "kernels/tet_geometry.h"

namespace hv {

// True where the rule has anything to decide: several blocks and the tetrahedron BVH built.
HV_HOST_DEVICE inline bool blocks_overlap_rule(const RenderParams& params) {
  return params.step.block_count > 1 && !params.tet_bvh.empty() &&
         params.tet_contested.size() == params.step.tets.size() &&
         params.step.tet_block.size() == params.step.tets.size();
}

// The local cell size a tetrahedron stands for: six times its volume (the rule compares, so
// no cube root is taken).
HV_HOST_DEVICE inline float tet_size_rank(const StepView& step, int32_t tet_id) {
  const Tet t = step.tets[tet_id];
  return std::fabs(orient3d(step.vertices[t.v[0]], step.vertices[t.v[1]], step.vertices[t.v[2]],
                            step.vertices[t.v[3]]));
}

// Whether tetrahedron a (its size rank and block) wins over b at a point both contain.
HV_HOST_DEVICE inline bool tet_beats(float rank_a, int32_t block_a, float rank_b, int32_t block_b) {
  return rank_a < rank_b || (rank_a == rank_b && block_a < block_b);
}

// Where, on the ray's stretch (lo, hi], a tetrahedron of a block other than `block` takes over:
// the tetrahedron whose stretch of the line (tet_line_stretch: exact, so it agrees with the
// walk's) overlaps (lo, hi] first, of several there the winner. With `must_beat` only those that
// beat (rank, block) count (a walk inside a cell asks what beats it); without, any (a walk that
// leaves its block asks what it is in next). tet -1 where none does.
struct TakeOver {
  int32_t tet = -1;
  float t = INFINITY;
};

HV_HOST_DEVICE inline TakeOver first_take_over(const RenderParams& params, const Ray& ray,
                                               int32_t block, float rank, bool must_beat, float lo,
                                               float hi) {
  TakeOver best;
  if (!(hi > lo)) return best;
  const StepView& step = params.step;
  float best_rank = INFINITY;
  int32_t best_block = 0;
  const Vec3f inv_dir = safe_inverse(ray.dir);
  int32_t stack[kBvhStackSize];
  int32_t size = 0;
  stack[size++] = 0;
  while (size > 0) {
    const BvhNode node = params.tet_bvh[stack[--size]];
    if (!ray_hits_box(node.bounds, ray.origin, inv_dir, lo, min_of(hi, best.t))) continue;
    if (node.count <= 0) {
      if (node.count < 0 && -node.count - 1 == block) continue;  // the own block's subtree
      if (size + 2 <= kBvhStackSize) {
        stack[size++] = node.first + 1;
        stack[size++] = node.first;
      }
      continue;
    }
    for (int32_t k = 0; k < node.count; ++k) {
      const int32_t other = params.tet_items[node.first + k];
      const int32_t other_block = step.tet_block[other];
      if (other_block == block) continue;
      const float other_rank = tet_size_rank(step, other);
      if (must_beat && !tet_beats(other_rank, other_block, rank, block)) continue;
      float s_lo, s_hi;
      if (!tet_line_stretch(step, other, ray, s_lo, s_hi)) continue;
      const float a = max_of(s_lo, lo), b = min_of(s_hi, hi);
      if (!(b > a)) continue;
      if (a < best.t ||
          (a == best.t && tet_beats(other_rank, other_block, best_rank, best_block))) {
        best.tet = other;
        best.t = a;
        best_rank = other_rank;
        best_block = other_block;
      }
    }
  }
  return best;
}

// The tetrahedron that wins at p among those containing it (within kPointInTetTolerance) in
// every block but exclude_block (-1: none excluded), or -1.
HV_HOST_DEVICE inline int32_t locate_owner(const RenderParams& params, const Vec3f& p,
                                           int32_t exclude_block) {
  if (params.tet_bvh.empty()) return -1;
  const StepView& step = params.step;
  int32_t found = -1, found_block = 0;
  float found_rank = INFINITY;
  int32_t stack[kBvhStackSize];
  int32_t size = 0;
  stack[size++] = 0;
  while (size > 0) {
    const BvhNode node = params.tet_bvh[stack[--size]];
    if (!node.bounds.contains(p)) continue;
    if (node.count <= 0) {
      if (node.count < 0 && -node.count - 1 == exclude_block) continue;
      if (size + 2 <= kBvhStackSize) {
        stack[size++] = node.first + 1;
        stack[size++] = node.first;
      }
      continue;
    }
    for (int32_t k = 0; k < node.count; ++k) {
      const int32_t tet = params.tet_items[node.first + k];
      const int32_t b = step.tet_block.empty() ? 0 : step.tet_block[tet];
      if (b == exclude_block) continue;
      float w[4];
      tet_barycentric(step, tet, p, w);
      if (!(w[0] >= -kPointInTetTolerance && w[1] >= -kPointInTetTolerance &&
            w[2] >= -kPointInTetTolerance && w[3] >= -kPointInTetTolerance)) {
        continue;
      }
      const float rank = tet_size_rank(step, tet);
      if (found < 0 || tet_beats(rank, b, found_rank, found_block)) {
        found = tet;
        found_rank = rank;
        found_block = b;
      }
    }
  }
  return found;
}

}  // namespace hv
