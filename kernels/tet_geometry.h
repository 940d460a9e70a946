// Tetrahedron geometry shared by the walks (kernels/tet_walk.h) and the point queries of the
// bounding-volume hierarchy (kernels/bvh.h, kernels/block_select.h).
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/step_view.h"

namespace hv {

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

}  // namespace hv
