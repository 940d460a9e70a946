// Tetrahedral cell walking (Weiler et al.; Marmitt and Slusallek's Plücker formulation) and
// cell location by walking (paper 6.2.1). Which face a ray leaves a cell through, and where, is
// decided by kernels/tet_crossing.h (exact signs, so a walk cannot loop); every walk stops after
// params.max_walk_steps tetrahedra.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/block_select.h"
#include "kernels/integrate.h"
#include "kernels/render_params.h"
#include "kernels/step_view.h"
#include "kernels/tet_crossing.h"
#include "kernels/tet_geometry.h"

namespace hv {

// Scalar and gradient at an exit point (weights over the face's local vertices).
HV_HOST_DEVICE inline void tet_face_values(const StepView& step, int32_t tet_id,
                                           const TetExit& exit, float& value, Vec3f& gradient) {
  const Tet tet = step.tets[tet_id];
  value = 0.0f;
  gradient = Vec3f{};
  const bool has_gradients = !step.vertex_gradients.empty();
  for (int k = 0; k < 3; ++k) {
    const int32_t v = tet.v[exit.local[k]];
    value += step.vertex_values[v] * exit.weight[k];
    if (has_gradients) gradient += step.vertex_gradients[v] * exit.weight[k];
  }
}

// Scalar and gradient at p interpolated in a tetrahedron (weights clamped to the cell, so a
// point a rounding error outside takes the nearest value inside).
HV_HOST_DEVICE inline void tet_point_values(const StepView& step, int32_t tet_id, const Vec3f& p,
                                            float& value, Vec3f& gradient) {
  float w[4];
  tet_barycentric(step, tet_id, p, w);
  float sum = 0.0f;
  for (int k = 0; k < 4; ++k) {
    w[k] = max_of(w[k], 0.0f);
    sum += w[k];
  }
  const Tet tet = step.tets[tet_id];
  value = 0.0f;
  gradient = Vec3f{};
  const bool has_gradients = !step.vertex_gradients.empty();
  for (int k = 0; k < 4; ++k) {
    const float wk = sum > 0.0f ? w[k] / sum : 0.25f;
    value += step.vertex_values[tet.v[k]] * wk;
    if (has_gradients) gradient += step.vertex_gradients[tet.v[k]] * wk;
  }
}

HV_HOST_DEVICE inline Vec3f tet_centroid(const StepView& step, int32_t tet_id) {
  const Tet tet = step.tets[tet_id];
  return (step.vertices[tet.v[0]] + step.vertices[tet.v[1]] + step.vertices[tet.v[2]] +
          step.vertices[tet.v[3]]) *
         0.25f;
}

// Cell location (paper 6.2.1): walk from the centroid of `start` toward p. Returns the
// tetrahedron containing p, or -1 when the walk reaches the block boundary first (p outside,
// or behind a concavity: the paper accepts that miss) or the step bound.
HV_HOST_DEVICE inline int32_t locate_by_walk(const StepView& step, const Vec3f& p, int32_t start,
                                             int32_t max_steps, PixelStats& stats) {
  const Vec3f from = tet_centroid(step, start);
  const Vec3f to_p = p - from;
  const float dist = length(to_p);
  if (!(dist > 0.0f)) return start;
  const Ray ray{from, to_p / dist};
  int32_t cur = start, entry = -1;
  for (int32_t n = 0; n < max_steps; ++n) {
    const TetExit exit = tet_exit(step, cur, entry, ray);
    if (exit.t >= dist) return cur;
    const int32_t next = step.neighbors[cur].n[exit.face];
    if (next < 0) return -1;
    entry = tet_face_toward(step, next, cur);
    cur = next;
  }
  ++stats.bound_hits;
  return -1;
}

// Walk from inside tetrahedron `tet_id` (the ray origin lies in it) until the block boundary
// or distance max_dist. Used backwards from a located point to find where the ray entered.
struct BoundaryWalk {
  int32_t tet = -1;
  int32_t face = -1;  // boundary face reached, or -1 when max_dist came first
  float t = 0.0f;     // distance of the boundary point (or max_dist)
  TetExit exit;
};
HV_HOST_DEVICE inline BoundaryWalk walk_to_boundary(const StepView& step, const Ray& ray,
                                                    int32_t tet_id, float max_dist,
                                                    int32_t max_steps, PixelStats& stats) {
  BoundaryWalk result;
  int32_t cur = tet_id, entry = -1;
  float t_prev = 0.0f;
  for (int32_t n = 0; n < max_steps; ++n) {
    const TetExit exit = tet_exit(step, cur, entry, ray);
    const float t = max_of(exit.t, t_prev);
    result.tet = cur;
    if (t >= max_dist) {
      result.t = max_dist;
      return result;
    }
    const int32_t next = step.neighbors[cur].n[exit.face];
    if (next < 0) {
      result.face = exit.face;
      result.t = t;
      result.exit = exit;
      return result;
    }
    entry = tet_face_toward(step, next, cur);
    cur = next;
    t_prev = t;
  }
  ++stats.bound_hits;
  result.t = t_prev;
  return result;
}

// The result of integrating along a walk.
struct WalkResult {
  float t_exit = 0.0f;    // where the walk ended
  int32_t left_mesh = 0;  // 1: through a boundary face; 0: t_max, opacity or the step bound
  int32_t last_tet = -1;  // the tetrahedron the walk ended in
};

// A step along the ray that moves past the rounding of t (and of the cells' clipping) there.
HV_HOST_DEVICE inline float progress_at(const RenderParams& params, float t) {
  return max_of(1e-4f * params.empty_step, 4e-7f * std::fabs(t));
}

// Integrates the ray through the near-body grid from tetrahedron `tet_id`, entered through
// entry_face (-1: the walk starts inside) at distance t_in with scalar s_in and gradient g_in,
// up to where the ray leaves every block or t_max. Contributions before skip_until are ignored
// (the overlap of an earlier layer, paper 6.2.2), so nothing is counted twice. Where blocks
// overlap (blocks_overlap_rule), the walk follows the finest block (kernels/block_select.h): at
// the first point of a cell's stretch where a tetrahedron of another block that beats the cell
// begins, the walk goes on in that tetrahedron; where it leaves a block through its boundary
// inside another block, it goes on in the winner there. Both questions compare the exact
// stretches of the line (tet_line_stretch) that the walk itself follows, so a switch always
// moves the walk on: at one point the switches climb the strict order, and a stretch is
// entered only where it overlaps what is left of the current one.
HV_HOST_DEVICE inline WalkResult walk_tets(const RenderParams& params, const Ray& ray,
                                           int32_t tet_id, int32_t entry_face, float t_in,
                                           float s_in, Vec3f g_in, float t_max, float skip_until,
                                           RayAccum& acc, PixelStats& stats) {
  const StepView& step = params.step;
  const bool overlap = blocks_overlap_rule(params);
  WalkResult result;
  result.t_exit = t_in;
  int32_t cur = tet_id, entry = entry_face;
  ShadeTerms sh_in = shade_terms(params.shade, g_in, ray.dir);
  for (int32_t n = 0; n < params.max_walk_steps; ++n) {
    result.last_tet = cur;
    const TetExit exit = tet_exit(step, cur, entry, ray);
    float t_out = max_of(exit.t, t_in);
    float s_out;
    Vec3f g_out;
    tet_face_values(step, cur, exit, s_out, g_out);
    ShadeTerms sh_out = shade_terms(params.shade, g_out, ray.dir);
    ++stats.steps;
    // Where another block's finer tetrahedron begins, this cell's stretch ends.
    TakeOver over;
    if (overlap && params.tet_contested[cur]) {
      over = first_take_over(params, ray, step.tet_block[cur], tet_size_rank(step, cur), true, t_in,
                             min_of(t_out, t_max));
    }
    const float t_end = over.tet >= 0 ? over.t : t_out;
    // The part of [t_in, t_end] that is after skip_until and before t_max.
    const float lo = max_of(t_in, skip_until);
    const float hi = min_of(t_end, t_max);
    if (hi > lo) {
      const float span = t_out - t_in;
      const float f0 = span > 0.0f ? (lo - t_in) / span : 0.0f;
      const float f1 = span > 0.0f ? (hi - t_in) / span : 1.0f;
      const float sa = s_in + (s_out - s_in) * f0, sb = s_in + (s_out - s_in) * f1;
      const ShadeTerms sha{sh_in.diffuse + (sh_out.diffuse - sh_in.diffuse) * f0,
                           sh_in.specular + (sh_out.specular - sh_in.specular) * f0};
      const ShadeTerms shb{sh_in.diffuse + (sh_out.diffuse - sh_in.diffuse) * f1,
                           sh_in.specular + (sh_out.specular - sh_in.specular) * f1};
      if (!integrate_segment(params, sa, sb, sha, shb, lo, hi - lo, acc)) ++stats.nan_samples;
    }
    if (t_end >= t_max) {
      result.t_exit = t_max;
      return result;
    }
    result.t_exit = t_end;
    if (is_opaque(acc)) return result;
    int32_t next = -1;
    if (over.tet < 0) {
      next = step.neighbors[cur].n[exit.face];
      if (next >= 0) {
        entry = tet_face_toward(step, next, cur);
      } else if (overlap) {
        // Out of this block: inside another one (or one that begins within the rounding of
        // t), the walk goes on in the winner there.
        over = first_take_over(params, ray, step.tet_block[cur], 0.0f, false, t_end,
                               t_end + progress_at(params, t_end));
      }
    }
    if (over.tet >= 0) {
      // Entered inside, not through a face: the values there.
      next = over.tet;
      entry = -1;
      result.t_exit = over.t;
      Vec3f g;
      tet_point_values(step, next, ray.origin + ray.dir * over.t, s_out, g);
      sh_out = shade_terms(params.shade, g, ray.dir);
    }
    if (next < 0) {
      result.left_mesh = 1;
      return result;
    }
    cur = next;
    t_in = result.t_exit;
    s_in = s_out;
    sh_in = sh_out;
  }
  ++stats.bound_hits;
  return result;
}

}  // namespace hv
