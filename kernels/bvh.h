// Bounding-volume-hierarchy queries (node layout in render_params.h; built on the host by
// lib/render/bvh_build.h): the nearest front-facing boundary triangle beyond a depth (the
// peeling of the multi-pass method, paper 6.2.2) and exact point location in the tetrahedra
// (the reference integrator and the camera's own cell).
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/render_params.h"
#include "kernels/step_view.h"
#include "kernels/tet_geometry.h"

namespace hv {

constexpr int kBvhStackSize = 64;

// Slab test of a box against [t_min, t_max] with precomputed inverse direction.
HV_HOST_DEVICE inline bool ray_hits_box(const Box3f& box, const Vec3f& origin, const Vec3f& inv_dir,
                                        float t_min, float t_max) {
  for (int axis = 0; axis < 3; ++axis) {
    float t0 = (box.lo[axis] - origin[axis]) * inv_dir[axis];
    float t1 = (box.hi[axis] - origin[axis]) * inv_dir[axis];
    if (t0 > t1) {
      const float tmp = t0;
      t0 = t1;
      t1 = tmp;
    }
    // NaN (0 * inf, the origin on a slab of a flat box) must not reject: fmax/fmin drop NaN.
    t_min = std::fmax(t_min, t0);
    t_max = std::fmin(t_max, t1);
    if (t_min > t_max) return false;
  }
  return true;
}

HV_HOST_DEVICE inline Vec3f safe_inverse(const Vec3f& dir) {
  Vec3f inv;
  for (int axis = 0; axis < 3; ++axis) {
    const float d = dir[axis];
    inv[axis] = d != 0.0f ? 1.0f / d : (std::signbit(d) ? -INFINITY : INFINITY);
  }
  return inv;
}

struct BoundaryHit {
  int32_t triangle = -1;
  float t = INFINITY;
  float u = 0.0f, v = 0.0f;  // the hit is (1-u-v) v0 + u v1 + v v2
};

// Relative tolerance on the triangle's barycentric coordinates: a ray through a shared edge
// of two boundary triangles hits at least one. A duplicate hit at the same depth is harmless,
// the overlap skip of the walk never counts a region twice.
constexpr float kTriangleEdgeTolerance = 1e-6f;

// Nearest boundary triangle facing the ray (the ray enters the mesh through it) after the hit
// (t_after, tri_after) in the order of (t, triangle id), and before t_before. Ordering ties by
// id peels coplanar faces of overlapping blocks (the same t) as separate layers.
HV_HOST_DEVICE inline BoundaryHit nearest_front_boundary(const RenderParams& params, const Ray& ray,
                                                         float t_after, int32_t tri_after,
                                                         float t_before) {
  BoundaryHit best;
  if (params.boundary_bvh.empty()) return best;
  const StepView& step = params.step;
  const Vec3f inv_dir = safe_inverse(ray.dir);
  int32_t stack[kBvhStackSize];
  int32_t size = 0;
  stack[size++] = 0;
  while (size > 0) {
    const BvhNode node = params.boundary_bvh[stack[--size]];
    const float limit = min_of(best.t, t_before);
    if (!ray_hits_box(node.bounds, ray.origin, inv_dir, t_after, limit)) continue;
    if (node.count == 0) {
      if (size + 2 <= kBvhStackSize) {
        stack[size++] = node.first + 1;
        stack[size++] = node.first;
      }
      continue;
    }
    for (int32_t k = 0; k < node.count; ++k) {
      const int32_t tri = params.boundary_items[node.first + k];
      const BoundaryTriangle bt = step.boundary[tri];
      const Vec3f p0 = step.vertices[bt.v[0]];
      const Vec3f e1 = step.vertices[bt.v[1]] - p0, e2 = step.vertices[bt.v[2]] - p0;
      const Vec3f pvec = cross(ray.dir, e2);
      const float det = dot(e1, pvec);  // > 0: the outward normal faces the ray
      if (!(det > 0.0f)) continue;
      const Vec3f tvec = ray.origin - p0;
      const float u = dot(tvec, pvec) / det;
      if (u < -kTriangleEdgeTolerance || u > 1.0f + kTriangleEdgeTolerance) continue;
      const Vec3f qvec = cross(tvec, e1);
      const float v = dot(ray.dir, qvec) / det;
      if (v < -kTriangleEdgeTolerance || u + v > 1.0f + kTriangleEdgeTolerance) continue;
      const float t = dot(e2, qvec) / det;
      const bool after = t > t_after || (t == t_after && tri > tri_after);
      const bool before = t < best.t || (t == best.t && tri < best.triangle);
      if (after && before && t < t_before) {
        best.triangle = tri;
        best.t = t;
        best.u = clamp_to(u, 0.0f, 1.0f);
        best.v = clamp_to(v, 0.0f, 1.0f - best.u);
      }
    }
  }
  return best;
}

// Tolerance of the point-in-tetrahedron test (barycentric weights >= -tolerance), so that a
// point on a shared face is inside one of the two cells whatever the rounding.
constexpr float kPointInTetTolerance = 1e-5f;

// A tetrahedron containing p (of block `block`, or of any block when block < 0; never of
// block `exclude_block`), or -1.
HV_HOST_DEVICE inline int32_t locate_tet_exact(const RenderParams& params, const Vec3f& p,
                                               int32_t block, int32_t exclude_block = -1) {
  if (params.tet_bvh.empty()) return -1;
  const StepView& step = params.step;
  int32_t stack[kBvhStackSize];
  int32_t size = 0;
  stack[size++] = 0;
  while (size > 0) {
    const BvhNode node = params.tet_bvh[stack[--size]];
    if (!node.bounds.contains(p)) continue;
    if (node.count <= 0) {  // inner (count -1 - b: all of block b, lib/render/bvh_build.cpp)
      if (node.count < 0 && block >= 0 && -node.count - 1 != block) continue;
      if (node.count < 0 && -node.count - 1 == exclude_block) continue;
      if (size + 2 <= kBvhStackSize) {
        stack[size++] = node.first + 1;
        stack[size++] = node.first;
      }
      continue;
    }
    for (int32_t k = 0; k < node.count; ++k) {
      const int32_t tet = params.tet_items[node.first + k];
      if (!step.tet_block.empty()) {
        const int32_t b = step.tet_block[tet];
        if ((block >= 0 && b != block) || (exclude_block >= 0 && b == exclude_block)) continue;
      }
      float w[4];
      tet_barycentric(step, tet, p, w);
      if (w[0] >= -kPointInTetTolerance && w[1] >= -kPointInTetTolerance &&
          w[2] >= -kPointInTetTolerance && w[3] >= -kPointInTetTolerance) {
        return tet;
      }
    }
  }
  return -1;
}

}  // namespace hv
