// The multi-pass method (paper Algorithm 3): the near-body boundary is peeled layer by layer.
// Each pass finds, per ray, the nearest front-facing boundary triangle beyond the previous
// layer (ray tracing the boundary BVH instead of rasterizing), integrates the AMR grid from
// where the ray left the near-body grid up to that layer, then walks the tetrahedra from the
// layer's triangle to the block boundary, ignoring the part before t_current (an overlapping
// block's layer that starts inside the previous one: the overlap is counted once).
//
// Entry points per pass so that the GPU can launch one pass at a time over all pixels:
//   multi_pass_begin (the layers the camera sits inside), then multi_pass_peel until it returns
//   false for every pixel, then multi_pass_end (the AMR behind the last layer, the pixel).
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/block_select.h"
#include "kernels/bvh.h"
#include "kernels/camera.h"
#include "kernels/ray_amr.h"
#include "kernels/render_params.h"
#include "kernels/tet_walk.h"

namespace hv {

// Per-pixel state between passes (trivially copyable: a device buffer of these).
struct MultiPassRay {
  RayAccum acc;
  float t_current = 0.0f;      // where the ray last left the near-body grid (tCurrent)
  float t_layer = 0.0f;        // depth of the last peeled layer (the front-depth buffer)
  int32_t last_triangle = -1;  // its triangle: layers are ordered by (depth, triangle)
  int32_t active = 0;
  PixelStats stats;
};

template <AmrStorage S>
HV_HOST_DEVICE inline void multi_pass_begin(const RenderParams& params, int px, int py,
                                            MultiPassRay& state) {
  state = MultiPassRay{};
  state.active = 1;
  const Ray ray = camera_ray(params.camera, px, py);
  // Blocks containing the eye have no front face before it: walk them from the eye first.
  // Where blocks overlap, one walk from the winner at the eye follows them all (walk_tets).
  const bool overlap = blocks_overlap_rule(params);
  int32_t winner = -1;
  for (uint64_t i = 0; overlap && i < params.camera_tets.size(); ++i) {
    const int32_t tet = params.camera_tets[i];
    if (winner < 0 || tet_beats(tet_size_rank(params.step, tet), params.step.tet_block[tet],
                                tet_size_rank(params.step, winner), params.step.tet_block[winner]))
      winner = tet;
  }
  for (uint64_t i = 0; i < params.camera_tets.size() && !is_opaque(state.acc); ++i) {
    const int32_t tet = params.camera_tets[i];
    if (overlap && tet != winner) continue;
    float s;
    Vec3f g;
    tet_point_values(params.step, tet, ray.origin, s, g);
    const WalkResult w = walk_tets(params, ray, tet, -1, 0.0f, s, g, INFINITY, state.t_current,
                                   state.acc, state.stats);
    state.t_current = max_of(state.t_current, w.t_exit);
    ++state.stats.layers;
  }
}

// One pass: returns true when this ray peeled a layer (another pass is needed).
template <AmrStorage S>
HV_HOST_DEVICE inline bool multi_pass_peel(const RenderParams& params, int px, int py,
                                           MultiPassRay& state) {
  if (!state.active) return false;
  if (is_opaque(state.acc)) {
    state.active = 0;
    return false;
  }
  const Ray ray = camera_ray(params.camera, px, py);
  const BoundaryHit hit =
      nearest_front_boundary(params, ray, state.t_layer, state.last_triangle, INFINITY);
  if (hit.triangle < 0) {
    state.active = 0;
    return false;
  }
  if (hit.t < state.t_current && blocks_overlap_rule(params)) {
    // A layer inside what the last walk covered: that walk followed every block the ray was
    // in (walk_tets), this one's included, so there is nothing left to integrate here.
    state.t_layer = hit.t;
    state.last_triangle = hit.triangle;
    ++state.stats.layers;
    return true;
  }
  march_amr<S>(params, ray, state.t_current, hit.t, state.acc, state.stats);
  const StepView& step = params.step;
  const BoundaryTriangle tri = step.boundary[hit.triangle];
  const Tet tet = step.tets[tri.tet];
  int32_t face = 0;  // the tetrahedron's face on the triangle: opposite its fourth vertex
  for (int k = 0; k < 4; ++k) {
    if (tet.v[k] != tri.v[0] && tet.v[k] != tri.v[1] && tet.v[k] != tri.v[2]) face = k;
  }
  const float w0 = 1.0f - hit.u - hit.v;
  float s = step.vertex_values[tri.v[0]] * w0 + step.vertex_values[tri.v[1]] * hit.u +
            step.vertex_values[tri.v[2]] * hit.v;
  Vec3f g;
  if (!step.vertex_gradients.empty()) {
    g = step.vertex_gradients[tri.v[0]] * w0 + step.vertex_gradients[tri.v[1]] * hit.u +
        step.vertex_gradients[tri.v[2]] * hit.v;
  }
  const WalkResult w = walk_tets(params, ray, tri.tet, face, hit.t, s, g, INFINITY, state.t_current,
                                 state.acc, state.stats);
  state.t_current = max_of(state.t_current, w.t_exit);
  state.t_layer = hit.t;
  state.last_triangle = hit.triangle;
  ++state.stats.layers;
  return true;
}

template <AmrStorage S>
HV_HOST_DEVICE inline void multi_pass_end(const RenderParams& params, int px, int py,
                                          MultiPassRay& state, Vec4f& rgba, float& depth) {
  const Ray ray = camera_ray(params.camera, px, py);
  if (!is_opaque(state.acc)) {
    march_amr<S>(params, ray, state.t_current, INFINITY, state.acc, state.stats);
  }
  rgba = finish_pixel(params, state.acc);
  depth = finish_depth(params, ray, state.acc);
}

// The whole method for one pixel (the CPU backend; the GPU runs the passes separately).
// max_layers bounds the peeling (each pass moves t_layer strictly forward).
template <AmrStorage S>
HV_HOST_DEVICE inline void multi_pass_pixel(const RenderParams& params, int px, int py, Vec4f& rgba,
                                            float& depth, PixelStats& stats) {
  MultiPassRay state;
  multi_pass_begin<S>(params, px, py, state);
  int32_t passes = 0;
  while (multi_pass_peel<S>(params, px, py, state)) {
    if (++passes >= params.max_walk_steps) {
      ++state.stats.bound_hits;
      break;
    }
  }
  multi_pass_end<S>(params, px, py, state, rgba, depth);
  stats.nan_samples += state.stats.nan_samples;
  stats.steps += state.stats.steps;
  stats.bound_hits += state.stats.bound_hits;
  stats.layers += state.stats.layers;
}

}  // namespace hv
