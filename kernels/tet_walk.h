// Tetrahedral cell walking (Weiler et al.; Marmitt and Slusallek's Plücker formulation) and
// cell location by walking (paper 6.2.1).
//
// Consistency: the exit face is chosen from the signs of the ray's Plücker side products with
// the tetrahedron's edges, each computed for the edge's canonical orientation (lower global
// vertex id first) from the same inputs, so two tetrahedra sharing a face see bit-identical
// values on its edges. A ray through an edge or a vertex therefore never finds the shared face
// "exiting" on both sides (no loop) nor "entering" on both (no leak). The exit point's
// barycentric weights on the face are ratios of the same side products, so the scalar where a
// ray leaves one tetrahedron is exactly the scalar where it enters the next. Every walk stops
// after params.max_walk_steps tetrahedra.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/integrate.h"
#include "kernels/render_params.h"
#include "kernels/step_view.h"

namespace hv {

// Local vertices of face f (opposite vertex f), counter-clockwise seen from outside for a
// positively oriented tetrahedron.
HV_HOST_DEVICE inline void tet_face_vertices(int face, int& a, int& b, int& c) {
  switch (face) {
    case 0:
      a = 1, b = 2, c = 3;
      break;
    case 1:
      a = 0, b = 3, c = 2;
      break;
    case 2:
      a = 0, b = 1, c = 3;
      break;
    default:
      a = 0, b = 2, c = 1;
      break;
  }
}

// Index 0..5 of the local edge (i, j), i < j: (0,1) (0,2) (0,3) (1,2) (1,3) (2,3).
HV_HOST_DEVICE inline int tet_edge_index(int i, int j) {
  return i == 0 ? j - 1 : (i == 1 ? j + 1 : 5);
}

// Side product of the ray with the directed line a -> b (positive: the ray passes the edge
// counter-clockwise seen along the ray). Origin-relative for precision.
HV_HOST_DEVICE inline float plucker_side(const Vec3f& a, const Vec3f& b, const Ray& ray) {
  return dot(ray.dir, cross(a - ray.origin, b - ray.origin));
}

// The six side products of one tetrahedron, each for the edge's canonical orientation.
struct TetSides {
  float side[6];  // side[tet_edge_index(i, j)]: for local i -> j, i < j
  HV_HOST_DEVICE float directed(int i, int j) const {
    return i < j ? side[tet_edge_index(i, j)] : -side[tet_edge_index(j, i)];
  }
};

HV_HOST_DEVICE inline TetSides tet_sides(const StepView& step, const Tet& tet, const Ray& ray) {
  TetSides sides;
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      const int32_t gi = tet.v[i], gj = tet.v[j];
      const float s = gi < gj ? plucker_side(step.vertices[gi], step.vertices[gj], ray)
                              : -plucker_side(step.vertices[gj], step.vertices[gi], ray);
      sides.side[tet_edge_index(i, j)] = s;
    }
  }
  return sides;
}

// Where a ray leaves a tetrahedron: the face, its three local vertices with barycentric
// weights of the exit point, and the ray distance.
struct TetExit {
  int32_t face = -1;
  int32_t local[3] = {0, 0, 0};
  float weight[3] = {0.0f, 0.0f, 0.0f};
  float t = 0.0f;
  int32_t consistent = 1;  // 0: no face passed the sign test (rounding); the best was taken
};

// The exit face among the faces other than entry_face (-1: the ray starts inside). The face
// whose three directed edges all have side >= 0 (not all zero) is the exit; ties (a ray through
// an edge or a vertex) take the one with the largest smallest side, then the lowest index.
HV_HOST_DEVICE inline TetExit tet_exit(const StepView& step, int32_t tet_id, int32_t entry_face,
                                       const Ray& ray) {
  const Tet tet = step.tets[tet_id];
  const TetSides sides = tet_sides(step, tet, ray);
  TetExit exit;
  float best = -INFINITY;
  for (int f = 0; f < 4; ++f) {
    if (f == entry_face) continue;
    int a, b, c;
    tet_face_vertices(f, a, b, c);
    const float sab = sides.directed(a, b), sbc = sides.directed(b, c), sca = sides.directed(c, a);
    if (!(sab + sbc + sca > 0.0f)) continue;
    const float lowest = min_of(sab, min_of(sbc, sca));
    if (lowest > best) {
      best = lowest;
      exit.face = f;
      exit.local[0] = a, exit.local[1] = b, exit.local[2] = c;
      exit.weight[0] = sbc, exit.weight[1] = sca, exit.weight[2] = sab;
    }
  }
  if (exit.face < 0) {
    // Only when the ray is degenerate (zero direction) or lies in a face plane: take the first
    // face that is not the entry; the walk still advances by topology and stays bounded.
    exit.face = entry_face == 0 ? 1 : 0;
    tet_face_vertices(exit.face, exit.local[0], exit.local[1], exit.local[2]);
    exit.weight[0] = exit.weight[1] = exit.weight[2] = 1.0f;
    best = -1.0f;
  }
  exit.consistent = best >= 0.0f ? 1 : 0;
  float sum = 0.0f;
  for (int k = 0; k < 3; ++k) {
    exit.weight[k] = max_of(exit.weight[k], 0.0f);
    sum += exit.weight[k];
  }
  if (!(sum > 0.0f)) {
    exit.weight[0] = exit.weight[1] = exit.weight[2] = 1.0f;
    sum = 3.0f;
  }
  Vec3f rel;
  for (int k = 0; k < 3; ++k) {
    exit.weight[k] /= sum;
    rel += (step.vertices[tet.v[exit.local[k]]] - ray.origin) * exit.weight[k];
  }
  exit.t = dot(rel, ray.dir);
  return exit;
}

// The face of tetrahedron `tet_id` across which `from` lies (its entry face), or -1.
HV_HOST_DEVICE inline int32_t tet_face_toward(const StepView& step, int32_t tet_id, int32_t from) {
  const TetNeighbors nb = step.neighbors[tet_id];
  for (int f = 0; f < 4; ++f) {
    if (nb.n[f] == from) return f;
  }
  return -1;
}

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

// Six times the signed volume of (a, b, c, d); positive for a positively oriented tetrahedron.
HV_HOST_DEVICE inline float orient3d(const Vec3f& a, const Vec3f& b, const Vec3f& c,
                                     const Vec3f& d) {
  return dot(b - a, cross(c - a, d - a));
}

// Barycentric weights of p in a tetrahedron (they sum to 1; all >= 0 inside).
HV_HOST_DEVICE inline void tet_barycentric(const StepView& step, int32_t tet_id, const Vec3f& p,
                                           float weight[4]) {
  const Tet tet = step.tets[tet_id];
  const Vec3f v0 = step.vertices[tet.v[0]], v1 = step.vertices[tet.v[1]];
  const Vec3f v2 = step.vertices[tet.v[2]], v3 = step.vertices[tet.v[3]];
  const float w0 = orient3d(p, v1, v2, v3), w1 = orient3d(v0, p, v2, v3);
  const float w2 = orient3d(v0, v1, p, v3), w3 = orient3d(v0, v1, v2, p);
  const float sum = w0 + w1 + w2 + w3;
  if (!(sum != 0.0f) || !std::isfinite(sum)) {
    weight[0] = weight[1] = weight[2] = weight[3] = 0.25f;
    return;
  }
  weight[0] = w0 / sum, weight[1] = w1 / sum, weight[2] = w2 / sum, weight[3] = w3 / sum;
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

// Integrates the ray through the block from tetrahedron `tet_id`, entered through entry_face
// (-1: the walk starts inside) at distance t_in with scalar s_in and gradient g_in, up to the
// block boundary or t_max. Contributions before skip_until are ignored (the overlap of an
// earlier layer, paper 6.2.2), so nothing is counted twice.
HV_HOST_DEVICE inline WalkResult walk_tets(const RenderParams& params, const Ray& ray,
                                           int32_t tet_id, int32_t entry_face, float t_in,
                                           float s_in, Vec3f g_in, float t_max, float skip_until,
                                           RayAccum& acc, PixelStats& stats) {
  const StepView& step = params.step;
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
    // The part of [t_in, t_out] that is after skip_until and before t_max.
    const float lo = max_of(t_in, skip_until);
    const float hi = min_of(t_out, t_max);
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
    if (t_out >= t_max) {
      result.t_exit = t_max;
      return result;
    }
    result.t_exit = t_out;
    if (is_opaque(acc)) return result;
    const int32_t next = step.neighbors[cur].n[exit.face];
    if (next < 0) {
      result.left_mesh = 1;
      return result;
    }
    entry = tet_face_toward(step, next, cur);
    cur = next;
    t_in = t_out;
    s_in = s_out;
    sh_in = sh_out;
  }
  ++stats.bound_hits;
  return result;
}

}  // namespace hv
