// The single-pass method (paper Algorithm 2): one traversal of the hybrid KD-tree per ray.
// AMR leaves are marched; in leaves that hold near-body cells every sample is located in the
// tetrahedral grid, and the first one inside switches the ray to cell walking until it leaves
// the block; then the KD stack is repaired to the exit point and the traversal goes on.
// Improvements over the paper: where the switch happens the ray is walked backwards to the
// boundary, so the grid is entered where it begins rather than at the next sample; and where
// the ray leaves a block inside an overlapping one, the tetrahedron BVH (built when a step has
// several blocks) locates the exit point there.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/bvh.h"
#include "kernels/camera.h"
#include "kernels/ray_amr.h"
#include "kernels/render_params.h"
#include "kernels/tet_walk.h"

namespace hv {

template <AmrStorage S>
HV_HOST_DEVICE inline void single_pass_pixel(const RenderParams& params, int px, int py,
                                             Vec4f& rgba, float& depth, PixelStats& stats) {
  const StepView& step = params.step;
  const Ray ray = camera_ray(params.camera, px, py);
  RayAccum acc;
  float t0 = 0.0f, t1 = INFINITY;
  if (!step.kd_nodes.empty() && clip_ray_to_box(ray, step.domain, t0, t1)) {
    KdTraversal trav;
    kd_begin(trav, t0, t1);
    // After a walk, the exit point itself is not probed again (it lies on the boundary).
    const float progress = 1e-4f * params.empty_step;
    float probe_from = t0;
    int32_t leaf;
    float t_leaf_near, t_leaf_far;
    int32_t n = 0;
    for (; n < params.max_walk_steps; ++n) {
      if (!kd_next_leaf(step.kd_nodes, ray, trav, leaf, t_leaf_near, t_leaf_far)) break;
      const int32_t start_tet = step.has_near_body() ? step.kd_nodes[leaf].child_or_tet : -1;
      LeafMarch m = march_leaf<S>(params, ray, leaf, t_leaf_near, t_leaf_far, start_tet, probe_from,
                                  acc, stats);
      if (is_opaque(acc)) break;
      if (m.cell < 0) continue;
      // Walk back from the located point to where the ray entered the grid (at most to the
      // previous sample, which was outside).
      const float t_lo = m.has_prev ? m.t_prev : max_of(t_leaf_near, probe_from);
      const Vec3f p = ray.origin + ray.dir * m.t_cell;
      const Ray back{p, -ray.dir};
      const BoundaryWalk bw = walk_to_boundary(step, back, m.cell, max_of(m.t_cell - t_lo, 0.0f),
                                               params.max_walk_steps, stats);
      float t_entry, s_entry;
      Vec3f g_entry;
      int32_t entry_face = -1;
      if (bw.face >= 0) {
        t_entry = m.t_cell - bw.t;
        entry_face = bw.face;
        tet_face_values(step, bw.tet, bw.exit, s_entry, g_entry);
      } else {
        t_entry = m.t_cell - bw.t;
        tet_point_values(step, bw.tet, ray.origin + ray.dir * t_entry, s_entry, g_entry);
      }
      if (m.has_prev && m.patch >= 0 && t_entry > m.t_prev) {
        const Vec3f pe = ray.origin + ray.dir * t_entry;
        const float s = amr_sample<S>(params, m.patch, pe);
        ++stats.steps;
        if (!segment_clear(params.tf, m.s_prev, s) &&
            !integrate_segment(params, m.s_prev, s, prev_shade<S>(params, ray, m),
                               amr_shade<S>(params, m.patch, pe, ray.dir), m.t_prev,
                               t_entry - m.t_prev, acc)) {
          ++stats.nan_samples;
        }
      }
      WalkResult w = walk_tets(params, ray, bw.tet, entry_face, t_entry, s_entry, g_entry, t1,
                               -INFINITY, acc, stats);
      if (w.left_mesh && w.t_exit < m.t_cell && !is_opaque(acc)) {
        // Rounding put the back-walked start on the boundary: walk on from the located point,
        // so that every pass of this loop moves the ray past a located sample.
        float s_cell;
        Vec3f g_cell;
        tet_point_values(step, m.cell, p, s_cell, g_cell);
        w = walk_tets(params, ray, m.cell, -1, m.t_cell, s_cell, g_cell, t1, -INFINITY, acc, stats);
      }
      // Overlapping blocks: where the ray leaves one block it may be inside another, which the
      // leaf's one start cell cannot find. With the tetrahedron BVH the exit point is located
      // in the other blocks and the walk goes on there (from the exit point: counted once).
      for (int32_t b = 1;
           b < step.block_count && w.left_mesh && !is_opaque(acc) && !params.tet_bvh.empty(); ++b) {
        const Vec3f q =
            ray.origin + ray.dir * (w.t_exit + max_of(progress, 4e-7f * std::fabs(w.t_exit)));
        const int32_t block = step.tet_block.empty() ? -1 : step.tet_block[w.last_tet];
        const int32_t other = locate_tet_exact(params, q, -1, block);
        if (other < 0) break;
        float s_q;
        Vec3f g_q;
        tet_point_values(step, other, ray.origin + ray.dir * w.t_exit, s_q, g_q);
        w = walk_tets(params, ray, other, -1, w.t_exit, s_q, g_q, t1, -INFINITY, acc, stats);
      }
      if (is_opaque(acc) || !w.left_mesh) break;
      const float resume = max_of(w.t_exit, m.t_cell);
      probe_from = resume + max_of(progress, 4e-7f * std::fabs(resume));  // a few float ulps
      kd_resume_at(trav, leaf, t_leaf_far, resume);
    }
    if (n == params.max_walk_steps) ++stats.bound_hits;
    if (trav.overflowed) ++stats.bound_hits;
  }
  rgba = finish_pixel(params, acc);
  depth = finish_depth(params, ray, acc);
}

}  // namespace hv
