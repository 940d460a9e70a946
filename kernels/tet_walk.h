// Tetrahedral cell walking (Weiler et al.; Marmitt and Slusallek's Plücker formulation) and
// cell location by walking (paper 6.2.1).
//
// Consistency: which face a ray leaves a tetrahedron through is decided from exact signs, not
// from rounded values. Each vertex is projected once along the ray onto a plane (the ray space
// of Woop, Benthin and Wald's watertight ray/triangle test, JCGT 2013); the side of the ray with
// an edge is the sign of a 2x2 determinant of its two projected vertices, computed exactly
// (a float filter, else double, where the products of floats are exact), with ties broken by
// one symbolic perturbation of the ray (Edelsbrunner and Mücke's simulation of simplicity). The
// signs are thus those of a real line against real points: two tetrahedra sharing a face see
// the same signs on its edges, and a ray through an edge or a vertex enters and leaves every
// tetrahedron it meets exactly once, in order along the ray, so a walk can neither loop among
// the tetrahedra around an edge nor leak between them. Rounded side products alone, as hv used
// to choose by, can call every face around an edge an exit when the ray runs along it (each
// is noise there), and the walk went round that ring until its step bound (issue 16).
//
// The values where the ray leaves (barycentric weights on the face, the distance) are ratios
// of the float Plücker side products of the face's edges, each computed for the edge's
// canonical orientation (lower global vertex id first), so the scalar where a ray leaves one
// tetrahedron is exactly the scalar where it enters the next. Every walk stops after
// params.max_walk_steps tetrahedra.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/integrate.h"
#include "kernels/render_params.h"
#include "kernels/step_view.h"
#include "kernels/tet_geometry.h"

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

// The side product of global vertices gi -> gj, computed for the edge's canonical orientation
// (lower id first), so every tetrahedron with this edge gets the same value.
HV_HOST_DEVICE inline float edge_side(const StepView& step, int32_t gi, int32_t gj,
                                      const Ray& ray) {
  return gi < gj ? plucker_side(step.vertices[gi], step.vertices[gj], ray)
                 : -plucker_side(step.vertices[gj], step.vertices[gi], ray);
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
      sides.side[tet_edge_index(i, j)] = edge_side(step, tet.v[i], tet.v[j], ray);
    }
  }
  return sides;
}

// Ray space of the exact side test: kz is the ray's dominant axis, (kx, ky, kz) a cyclic order
// of the axes, kx and ky swapped where dir[kz] < 0, so that the determinant of two projected
// points (ray_side_sign) has the sign of their Plücker side product.
struct RaySpace {
  int32_t kx = 0, ky = 1, kz = 2;
  float dx = 0.0f, dy = 0.0f, dz = 1.0f;  // dir[kx], dir[ky], dir[kz]
};

HV_HOST_DEVICE inline RaySpace ray_space(const Ray& ray) {
  const float ax = std::fabs(ray.dir.x), ay = std::fabs(ray.dir.y), az = std::fabs(ray.dir.z);
  RaySpace rs;
  rs.kz = ax > ay ? (ax > az ? 0 : 2) : (ay > az ? 1 : 2);
  rs.kx = rs.kz == 2 ? 0 : rs.kz + 1;
  rs.ky = rs.kx == 2 ? 0 : rs.kx + 1;
  if (ray.dir[rs.kz] < 0.0f) {
    const int32_t k = rs.kx;
    rs.kx = rs.ky;
    rs.ky = k;
  }
  rs.dx = ray.dir[rs.kx], rs.dy = ray.dir[rs.ky], rs.dz = ray.dir[rs.kz];
  return rs;
}

// A vertex projected along the ray onto the plane through the ray origin normal to axis kz
// (times dir[kz], which saves a division). The point depends on the vertex and the ray alone,
// so every tetrahedron that asks gets it bit for bit: the side signs below are then those of
// one set of real points, which is what makes them consistent.
struct RayPoint {
  float x = 0.0f, y = 0.0f;
};

HV_HOST_DEVICE inline RayPoint ray_project(const RaySpace& rs, const Ray& ray, const Vec3f& v) {
  const Vec3f a = v - ray.origin;
  return {a[rs.kx] * rs.dz - rs.dx * a[rs.kz], a[rs.ky] * rs.dz - rs.dy * a[rs.kz]};
}

// The side (+1 or -1) of the ray with the directed edge a -> b of projected points: the exact
// sign of a.x b.y - a.y b.x. Where that is 0 (the ray meets the edge's line), the sign it takes
// when the ray is moved by (e, e^2) in ray space for an infinitesimal e > 0 (simulation of
// simplicity): the same move for every edge, so the tie is broken as one real ray would break
// it. 0 only for an edge along the ray (a == b): faces on it are never crossed.
HV_HOST_DEVICE inline int32_t ray_side_sign(const RayPoint& a, const RayPoint& b) {
  const float l = a.x * b.y, r = a.y * b.x;
  const float det = l - r;
  // Float filter: the rounded determinant is within 3u (|l| + |r|) of the exact one, u = 2^-24
  // (Shewchuk's ccwerrboundA, with a margin; an FMA only makes the error smaller); the absolute
  // term covers subnormal products.
  const float bound = 2.4e-7f * (std::fabs(l) + std::fabs(r)) + 1e-36f;
  if (det > bound) return 1;
  if (det < -bound) return -1;
  // Products of two floats are exact in double, and a rounded difference keeps its sign.
  const double exact = double(a.x) * double(b.y) - double(a.y) * double(b.x);
  if (exact > 0.0) return 1;
  if (exact < 0.0) return -1;
  // With the ray at (e, e^2) the determinant is exact + e (a.y - b.y) + e^2 (b.x - a.x).
  if (a.y != b.y) return a.y > b.y ? 1 : -1;
  if (a.x != b.x) return b.x > a.x ? 1 : -1;
  return 0;
}

// The exact side signs of one tetrahedron's edges, each for the edge's canonical orientation.
struct TetSideSigns {
  int8_t sign[6];  // sign[tet_edge_index(i, j)]: for local i -> j, i < j
  HV_HOST_DEVICE int32_t directed(int i, int j) const {
    return i < j ? sign[tet_edge_index(i, j)] : -sign[tet_edge_index(j, i)];
  }
};

HV_HOST_DEVICE inline TetSideSigns tet_side_signs(const StepView& step, const Tet& tet,
                                                  const Ray& ray) {
  const RaySpace rs = ray_space(ray);
  RayPoint p[4];
  for (int k = 0; k < 4; ++k) p[k] = ray_project(rs, ray, step.vertices[tet.v[k]]);
  TetSideSigns signs;
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      const int32_t s =
          tet.v[i] < tet.v[j] ? ray_side_sign(p[i], p[j]) : -ray_side_sign(p[j], p[i]);
      signs.sign[tet_edge_index(i, j)] = static_cast<int8_t>(s);
    }
  }
  return signs;
}

// The face a walk leaves a tetrahedron through, by the exact signs (perturbed as above, the
// ray never meets an edge): a line that meets a tetrahedron lies inside the projections of
// exactly two of its faces, one it passes counter-clockwise (all three directed edges +1: the
// face the ray leaves through) and one clockwise (all -1: the face it enters through). So a
// walk that entered through the entry face leaves through the other: the forward face, or,
// where it came in through the forward face itself, the backward one. That happens only in a
// tangled mesh, at a tetrahedron that overlaps the one before instead of lying beyond their
// shared face (an inverted cell its generator wrote in positive order, as GMSH did, issue 16):
// stepping back through it reaches the cell that really lies beyond, as a walk that counts
// inverted cells negative would, and every tetrahedron the line crosses is still met at most
// once (each has two faces on the line, each face two sides, so the crossings form paths from
// boundary face to boundary face), so the walk ends. direction: +1 forward, -1 backward.
struct ExitFace {
  int32_t face = -1;  // -1: no face other than entry_face lies on the ray (it misses the cell)
  int32_t direction = 1;
};

HV_HOST_DEVICE inline ExitFace tet_exit_face(const StepView& step, const Tet& tet,
                                             int32_t entry_face, const Ray& ray) {
  const TetSideSigns signs = tet_side_signs(step, tet, ray);
  ExitFace backward;
  for (int f = 0; f < 4; ++f) {
    if (f == entry_face) continue;
    int a, b, c;
    tet_face_vertices(f, a, b, c);
    const int32_t sab = signs.directed(a, b), sbc = signs.directed(b, c),
                  sca = signs.directed(c, a);
    if (sab > 0 && sbc > 0 && sca > 0) return ExitFace{f, 1};
    if (sab < 0 && sbc < 0 && sca < 0) backward = ExitFace{f, -1};
  }
  return backward;
}

// Where a ray leaves a tetrahedron: the face, its three local vertices with barycentric
// weights of the exit point, and the ray distance.
struct TetExit {
  int32_t face = -1;
  int32_t local[3] = {0, 0, 0};
  float weight[3] = {0.0f, 0.0f, 0.0f};
  float t = 0.0f;
  int32_t consistent = 1;  // 0: no face lies on the ray by the exact test (tet_exit_face)
};

// The face a walk leaves through (tet_exit_face; entry_face -1: the ray starts inside). Where
// the exact test finds none (a walk begun in a cell the ray only grazes by rounding, as on a
// boundary triangle that a tolerance admitted), the rounded side products choose as hv did
// before: the face whose three directed edges all have side >= 0 (not all zero), ties to the
// largest smallest side, then the lowest index.
HV_HOST_DEVICE inline TetExit tet_exit(const StepView& step, int32_t tet_id, int32_t entry_face,
                                       const Ray& ray) {
  const Tet tet = step.tets[tet_id];
  TetExit exit;
  const ExitFace chosen = tet_exit_face(step, tet, entry_face, ray);
  exit.face = chosen.face;
  if (exit.face >= 0) {
    int a, b, c;
    tet_face_vertices(exit.face, a, b, c);
    exit.local[0] = a, exit.local[1] = b, exit.local[2] = c;
    // Backward through a face the side products are all negative; the ratios are the same.
    const float sign = float(chosen.direction);
    exit.weight[0] = sign * edge_side(step, tet.v[b], tet.v[c], ray);
    exit.weight[1] = sign * edge_side(step, tet.v[c], tet.v[a], ray);
    exit.weight[2] = sign * edge_side(step, tet.v[a], tet.v[b], ray);
  } else {
    exit.consistent = 0;
    const TetSides sides = tet_sides(step, tet, ray);
    float best = -INFINITY;
    for (int f = 0; f < 4; ++f) {
      if (f == entry_face) continue;
      int a, b, c;
      tet_face_vertices(f, a, b, c);
      const float sab = sides.directed(a, b), sbc = sides.directed(b, c),
                  sca = sides.directed(c, a);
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
      // Only when the ray is degenerate (zero direction) or lies in a face plane: take the
      // first face that is not the entry; the walk still advances by topology and stays bounded.
      exit.face = entry_face == 0 ? 1 : 0;
      tet_face_vertices(exit.face, exit.local[0], exit.local[1], exit.local[2]);
      exit.weight[0] = exit.weight[1] = exit.weight[2] = 1.0f;
    }
  }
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
