// Ray marching of the off-body AMR grid through the KD-tree leaves (Kähler et al.'s
// single-pass AMR ray casting, as both of the paper's methods use it): in each leaf the finest
// patch there is sampled at the step of its level; consecutive samples bound one segment.
// For the single-pass method a leaf march can also probe, at every sample, whether the point
// lies in the near-body grid (cell location from the leaf's start tetrahedron).
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/amr_sample.h"
#include "kernels/integrate.h"
#include "kernels/kd_traverse.h"
#include "kernels/render_params.h"
#include "kernels/tet_walk.h"

namespace hv {

struct LeafMarch {
  int32_t cell = -1;  // >= 0: the near-body cell found at t_cell; the march stopped there
  float t_cell = 0.0f;
  int32_t patch = -1;    // the leaf's patch, -1 if none
  int32_t has_prev = 0;  // a sample before t_cell exists (t_prev, s_prev, sh_prev)
  float t_prev = 0.0f;
  float s_prev = 0.0f;
  ShadeTerms sh_prev;  // valid when sh_prev_ready (else prev_shade computes it)
  int32_t sh_prev_ready = 0;
  int32_t k_prev = -1;  // the previous sample's index k (at t_near + k dt), -1 if off that grid
};

// The shading terms of an AMR sample (its gradient costs a 32-value stencil and the shading a
// pow, so the march takes them only for the ends of segments that can show).
template <AmrStorage S>
HV_HOST_DEVICE inline ShadeTerms amr_shade(const RenderParams& params, int32_t patch,
                                           const Vec3f& p, const Vec3f& ray_dir) {
  if (params.shade.enabled == 0) return ShadeTerms{};
  return shade_terms(params.shade, amr_march_gradient<S>(params, patch, p), ray_dir);
}

// The previous sample's shading terms, computed now if the march skipped them.
template <AmrStorage S>
HV_HOST_DEVICE inline const ShadeTerms& prev_shade(const RenderParams& params, const Ray& ray,
                                                   LeafMarch& m) {
  if (!m.sh_prev_ready) {
    m.sh_prev = amr_shade<S>(params, m.patch, ray.origin + ray.dir * m.t_prev, ray.dir);
    m.sh_prev_ready = 1;
  }
  return m.sh_prev;
}

// Marches the leaf over [t_near, t_far]. When start_tet >= 0, sample points at or after
// probe_from are first located in the near-body grid, and the march stops at the first one
// inside, leaving the segment that ends there to the caller (it knows where the grid begins).
template <AmrStorage S>
HV_HOST_DEVICE inline LeafMarch march_leaf(const RenderParams& params, const Ray& ray, int32_t leaf,
                                           float t_near, float t_far, int32_t start_tet,
                                           float probe_from, RayAccum& acc, PixelStats& stats) {
  const StepView& step = params.step;
  const KdNode node = step.kd_nodes[leaf];
  LeafMarch m;
  const uint32_t patch_id = node.patch_id();
  m.patch = patch_id != KdNode::kNoPatch && patch_id < step.patches.size()
                ? static_cast<int32_t>(patch_id)
                : -1;
  if (m.patch < 0 && start_tet < 0) return m;  // empty space
  // Without a patch the samples only probe for the grid: at least four per leaf crossing.
  const float dt = m.patch >= 0 ? amr_step(params, step.patches[m.patch])
                                : min_of(params.empty_step, 0.25f * (t_far - t_near));
  // Sample k lies at t_near + k dt (the last one at t_far), so that a skip lands on a sample
  // the march would have taken.
  const bool skipping = m.patch >= 0 && start_tet < 0 && !step.brick_starts.empty();
  // Segments between consecutive samples of that grid are one step long: the patch's
  // constant-step table gives them (integrate_step_table).
  const int32_t table =
      m.patch >= 0 && params.step_tables.size > 0 ? params.step_tables.patch_table[m.patch] : -1;
  int32_t k = 0;
  bool on_grid = true;  // t = t_near + k dt
  float t = t_near;
  for (int32_t n = 0; n < params.max_walk_steps; ++n) {
    const Vec3f p = ray.origin + ray.dir * t;
    if (start_tet >= 0 && t >= probe_from) {
      int32_t cell = locate_by_walk(step, p, start_tet, params.max_walk_steps, stats);
      // Several blocks: the leaf's one start cell lies in one of them, and a walk from it
      // cannot reach the others; the tetrahedron BVH finds the point there.
      if (cell < 0 && blocks_overlap_rule(params)) cell = locate_tet_exact(params, p, -1);
      if (cell >= 0) {
        m.cell = cell;
        m.t_cell = t;
        return m;
      }
    }
    if (m.patch >= 0) {
      const float s = amr_sample<S>(params, m.patch, p);
      ShadeTerms sh;
      int32_t sh_ready = 0;
      if (m.has_prev) {
        ++stats.steps;
        // A clear segment adds nothing: its ends are shaded only if a later segment shows.
        if (!segment_clear(params.tf, m.s_prev, s)) {
          sh = amr_shade<S>(params, m.patch, p, ray.dir);
          sh_ready = 1;
          const ShadeTerms& sh0 = prev_shade<S>(params, ray, m);
          const bool regular = table >= 0 && on_grid && m.k_prev >= 0 && k == m.k_prev + 1;
          if (!(regular && integrate_step_table(params, table, m.s_prev, s, sh0, sh, m.t_prev,
                                                t - m.t_prev, acc)) &&
              !integrate_segment(params, m.s_prev, s, sh0, sh, m.t_prev, t - m.t_prev, acc)) {
            ++stats.nan_samples;
          }
          if (is_opaque(acc)) return m;
        }
      }
      m.has_prev = 1;
      m.t_prev = t;
      m.s_prev = s;
      m.sh_prev = sh;
      m.sh_prev_ready = sh_ready;
      m.k_prev = on_grid ? k : -1;
      // Empty-space skipping: in a brick whose whole value range is clear every segment
      // between samples inside it is clear, so the march goes on from the last sample in it
      // (kept at a hundredth of a step or more from the brick's side). The segment from here to
      // there is clear by its ends, so the image is the same as without the skip. Only a
      // clear sample can lie in a clear brick, so only those look their brick up.
      if (skipping && t < t_far && segment_clear(params.tf, s, s)) {
        const AmrBrick brick = amr_brick_at(step, m.patch, p);
        float t_in = t, t_out = INFINITY;
        if (segment_clear(params.tf, brick.range.lo, brick.range.hi) &&
            clip_ray_to_box(ray, brick.box, t_in, t_out)) {
          // The margin also covers the rounding of t and p (a few ulps of t_out).
          // A brick unbounded along the ray holds the rest of the leaf.
          const float margin = 0.01f + 1e-6f * std::fabs(t_out) / dt;
          const float last = t_out < 3.0e38f ? std::floor((t_out - t_near) / dt - margin) : 2.0e9f;
          if (last > static_cast<float>(k) + 1.0f) {
            k = last < 2.0e9f ? static_cast<int32_t>(last) - 1 : 2000000000;
          }
        }
      }
    }
    if (t >= t_far) return m;
    ++k;
    const float next = t_near + static_cast<float>(k) * dt;
    on_grid = next > t && next < t_far;
    t = on_grid ? next : t_far;  // a step below float resolution ends the leaf
  }
  ++stats.bound_hits;
  return m;
}

// Integrates the AMR grid alone over [t_a, t_b] (multi-pass: between near-body layers).
template <AmrStorage S>
HV_HOST_DEVICE inline void march_amr(const RenderParams& params, const Ray& ray, float t_a,
                                     float t_b, RayAccum& acc, PixelStats& stats) {
  const StepView& step = params.step;
  if (step.kd_nodes.empty() || step.patches.empty() || !(t_a < t_b)) return;
  float t0 = t_a, t1 = t_b;
  if (!clip_ray_to_box(ray, step.domain, t0, t1)) return;
  KdTraversal trav;
  kd_begin(trav, t0, t1);
  int32_t leaf;
  float t_leaf_near, t_leaf_far;
  for (int32_t n = 0; n < params.max_walk_steps; ++n) {
    if (!kd_next_leaf(step.kd_nodes, ray, trav, leaf, t_leaf_near, t_leaf_far)) return;
    march_leaf<S>(params, ray, leaf, t_leaf_near, t_leaf_far, -1, INFINITY, acc, stats);
    if (is_opaque(acc)) return;
  }
  ++stats.bound_hits;
}

}  // namespace hv
