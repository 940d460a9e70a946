// The reference integrator (DESIGN.md decision 9): the ground truth the other methods are
// measured against. Uniform steps of params.reference_step along the ray; at each step's
// midpoint the field is found by exact point location (the tetrahedra through their BVH, where
// the near-body grid exists; else the finest AMR patch through the KD-tree), held over the
// step (no pre-integration). Slow by design.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/amr_sample.h"
#include "kernels/bvh.h"
#include "kernels/camera.h"
#include "kernels/integrate.h"
#include "kernels/render_params.h"
#include "kernels/tet_walk.h"

namespace hv {

// Scalar and gradient at p; false where no grid covers p. An AMR value in a clear range of the
// transfer function (segment_clear) shows nothing, so its gradient is left zero.
template <AmrStorage S>
HV_HOST_DEVICE inline bool sample_exact(const RenderParams& params, const Vec3f& p, float& value,
                                        Vec3f& gradient) {
  const StepView& step = params.step;
  const int32_t tet = locate_tet_exact(params, p, -1);
  if (tet >= 0) {
    tet_point_values(step, tet, p, value, gradient);
    return true;
  }
  const int32_t patch = amr_patch_at(step, p);
  if (patch < 0) return false;
  value = amr_sample<S>(params, patch, p);
  gradient = params.shade.enabled && !segment_clear(params.tf, value, value)
                 ? amr_gradient<S>(params, patch, p)
                 : Vec3f{};
  return true;
}

// Uniform steps over the domain box (which holds the near-body grid too).
template <AmrStorage S>
HV_HOST_DEVICE inline void reference_pixel(const RenderParams& params, int px, int py, Vec4f& rgba,
                                           float& depth, PixelStats& stats) {
  const Ray ray = camera_ray(params.camera, px, py);
  RayAccum acc;
  float t0 = 0.0f, t1 = INFINITY;
  const float h = params.reference_step;
  if (h > 0.0f && clip_ray_to_box(ray, params.step.domain, t0, t1)) {
    const float span = t1 - t0;
    const float count = std::ceil(span / h);
    // The step bound scaled: a reference ray may take many more steps than a cell walk.
    const float limit = 64.0f * static_cast<float>(params.max_walk_steps);
    const int64_t steps = static_cast<int64_t>(min_of(count, limit));
    if (count > limit) ++stats.bound_hits;
    for (int64_t k = 0; k < steps && !is_opaque(acc); ++k) {
      const float ta = t0 + static_cast<float>(k) * h;
      const float len = min_of(h, t1 - ta);
      if (!(len > 0.0f)) break;
      const Vec3f p = ray.origin + ray.dir * (ta + 0.5f * len);
      float s;
      Vec3f g;
      if (!sample_exact<S>(params, p, s, g)) continue;
      ++stats.steps;
      if (!std::isfinite(s)) {
        ++stats.nan_samples;
        continue;
      }
      if (segment_clear(params.tf, s, s)) continue;  // adds nothing
      integrate_point(params.tf, s, shade_terms(params.shade, g, ray.dir), ta, len, acc);
    }
  }
  rgba = finish_pixel(params, acc);
  depth = finish_depth(params, ray, acc);
}

}  // namespace hv
