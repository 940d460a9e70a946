// Where a ray crosses a tetrahedron, decided consistently: the exact side signs, the exit face
// and the exit point's weights and distance, shared by the walks (kernels/tet_walk.h) and the
// overlap rule's stretch queries (kernels/block_select.h).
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
// tetrahedron is exactly the scalar where it enters the next.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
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

// The two faces the (perturbed) line passes, by the exact signs: one with all three directed
// edges positive, one with all negative. For a positive cell the positive one is where the line
// leaves it (ahead) and the negative one where it enters (behind); an inverted (tangled) cell
// has them the other way round. False where the line misses the cell.
struct LineFaces {
  int32_t behind = -1, ahead = -1;
  int32_t behind_direction = -1, ahead_direction = 1;  // the face_crossing sign of each
};

HV_HOST_DEVICE inline bool tet_line_faces(const StepView& step, const Tet& tet, const Ray& ray,
                                          LineFaces& faces) {
  const TetSideSigns signs = tet_side_signs(step, tet, ray);
  int32_t face_pos = -1, face_neg = -1;
  for (int f = 0; f < 4; ++f) {
    int a, b, c;
    tet_face_vertices(f, a, b, c);
    const int32_t sab = signs.directed(a, b), sbc = signs.directed(b, c),
                  sca = signs.directed(c, a);
    if (sab > 0 && sbc > 0 && sca > 0) face_pos = f;
    if (sab < 0 && sbc < 0 && sca < 0) face_neg = f;
  }
  if (face_pos < 0 || face_neg < 0) return false;
  const bool inverted = orient3d(step.vertices[tet.v[0]], step.vertices[tet.v[1]],
                                 step.vertices[tet.v[2]], step.vertices[tet.v[3]]) < 0.0f;
  faces.ahead = inverted ? face_neg : face_pos;
  faces.behind = inverted ? face_pos : face_neg;
  faces.ahead_direction = inverted ? -1 : 1;
  faces.behind_direction = -faces.ahead_direction;
  return true;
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

// The weights made barycentric (clamped to the face, summing to 1) and the distance of the
// crossing point. One function for the walk's exit and the stretch of a line (tet_line_stretch),
// so both give the same float for the same face.
HV_HOST_DEVICE inline void finish_crossing(const StepView& step, const Tet& tet, const Ray& ray,
                                           TetExit& exit) {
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
}

// The crossing of face f by the ray's line, which passes it with the given sign (+1: all three
// directed edges positive, -1: all negative): weights from the edges' canonical side products.
HV_HOST_DEVICE inline TetExit face_crossing(const StepView& step, const Tet& tet, int32_t face,
                                            int32_t direction, const Ray& ray) {
  TetExit exit;
  exit.face = face;
  int a, b, c;
  tet_face_vertices(face, a, b, c);
  exit.local[0] = a, exit.local[1] = b, exit.local[2] = c;
  // Backward through a face the side products are all negative; the ratios are the same.
  const float sign = float(direction);
  exit.weight[0] = sign * edge_side(step, tet.v[b], tet.v[c], ray);
  exit.weight[1] = sign * edge_side(step, tet.v[c], tet.v[a], ray);
  exit.weight[2] = sign * edge_side(step, tet.v[a], tet.v[b], ray);
  finish_crossing(step, tet, ray, exit);
  return exit;
}

// The face a walk leaves through (tet_exit_face; entry_face -1: the ray starts inside). Where
// the exact test finds none (a walk begun in a cell the ray only grazes by rounding, as on a
// boundary triangle that a tolerance admitted), the rounded side products choose as hv did
// before: the face whose three directed edges all have side >= 0 (not all zero), ties to the
// largest smallest side, then the lowest index.
HV_HOST_DEVICE inline TetExit tet_exit(const StepView& step, int32_t tet_id, int32_t entry_face,
                                       const Ray& ray) {
  const Tet tet = step.tets[tet_id];
  if (entry_face < 0) {
    // Starting inside, the walk leaves through the face of the line that lies ahead (the
    // backward one of an inverted cell), so that its stretch is the cell's stretch of the line
    // (tet_line_stretch), which the overlap rule compares.
    LineFaces faces;
    if (tet_line_faces(step, tet, ray, faces))
      return face_crossing(step, tet, faces.ahead, faces.ahead_direction, ray);
  }
  const ExitFace chosen = tet_exit_face(step, tet, entry_face, ray);
  if (chosen.face >= 0) return face_crossing(step, tet, chosen.face, chosen.direction, ray);
  TetExit exit;
  // No face by the exact test: the rounded side products choose.
  exit.consistent = 0;
  const TetSides sides = tet_sides(step, tet, ray);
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
    // Only when the ray is degenerate (zero direction) or lies in a face plane: take the
    // first face that is not the entry; the walk still advances by topology and stays bounded.
    exit.face = entry_face == 0 ? 1 : 0;
    tet_face_vertices(exit.face, exit.local[0], exit.local[1], exit.local[2]);
    exit.weight[0] = exit.weight[1] = exit.weight[2] = 1.0f;
  }
  finish_crossing(step, tet, ray, exit);
  return exit;
}

// The stretch [t_lo, t_hi] of the ray's line inside tetrahedron `tet_id`: the distances where
// it crosses the face behind and the face ahead (tet_line_faces), from face_crossing, so a
// tetrahedron's stretch begins exactly where its neighbour's, computed for the shared face,
// ends, and ends where a walk inside it leaves it. On a sliver the rounded distances may come
// out in the wrong order (t_lo > t_hi): such a stretch is empty, as the walk would find it (it
// leaves at once). False where the (perturbed) line misses the tetrahedron.
HV_HOST_DEVICE inline bool tet_line_stretch(const StepView& step, int32_t tet_id, const Ray& ray,
                                            float& t_lo, float& t_hi) {
  const Tet tet = step.tets[tet_id];
  LineFaces faces;
  if (!tet_line_faces(step, tet, ray, faces)) return false;
  t_lo = face_crossing(step, tet, faces.behind, faces.behind_direction, ray).t;
  t_hi = face_crossing(step, tet, faces.ahead, faces.ahead_direction, ray).t;
  return true;
}

// The face of tetrahedron `tet_id` across which `from` lies (its entry face), or -1.
HV_HOST_DEVICE inline int32_t tet_face_toward(const StepView& step, int32_t tet_id, int32_t from) {
  const TetNeighbors nb = step.neighbors[tet_id];
  for (int f = 0; f < 4; ++f) {
    if (nb.n[f] == from) return f;
  }
  return -1;
}

}  // namespace hv
