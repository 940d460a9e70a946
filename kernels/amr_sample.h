// Sampling the off-body AMR grid: trilinear interpolation inside one patch (its ghost layer
// makes that continuous across same-level patch boundaries), central-difference gradients, the
// per-level ray step (paper 6.2.1), and point location of the finest patch through the KD-tree.
// Samplers are templated on the AMR storage (render_params.h): the storage is chosen once per
// launch, never per sample.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/render_params.h"
#include "kernels/step_view.h"

namespace hv {

// Trilinear value at p from the step's samples; positions outside the sample grid clamp to its
// border.
HV_HOST_DEVICE inline float amr_sample_linear(const StepView& step, const AmrPatchView& patch,
                                              const Vec3f& p) {
  int32_t base[3];
  float frac[3];
  for (int axis = 0; axis < 3; ++axis) {
    const int32_t n = patch.dims[axis];
    float f = (p[axis] - patch.origin[axis]) / patch.spacing[axis];
    f = clamp_to(f, 0.0f, static_cast<float>(n - 1));
    int32_t i = static_cast<int32_t>(f);
    if (i > n - 2) i = n - 2 < 0 ? 0 : n - 2;
    base[axis] = i;
    frac[axis] = n > 1 ? f - static_cast<float>(i) : 0.0f;
  }
  const int64_t sx = 1, sy = patch.dims[0], sz = int64_t(patch.dims[0]) * patch.dims[1];
  const int64_t dx = patch.dims[0] > 1 ? sx : 0, dy = patch.dims[1] > 1 ? sy : 0;
  const int64_t dz = patch.dims[2] > 1 ? sz : 0;
  const float* v = step.amr_values.data() + patch.sample_offset + base[0] * sx + base[1] * sy +
                   int64_t(base[2]) * sz;
  const float fx = frac[0], fy = frac[1], fz = frac[2];
  const float c00 = v[0] + (v[dx] - v[0]) * fx;
  const float c10 = v[dy] + (v[dy + dx] - v[dy]) * fx;
  const float c01 = v[dz] + (v[dz + dx] - v[dz]) * fx;
  const float c11 = v[dz + dy] + (v[dz + dy + dx] - v[dz + dy]) * fx;
  const float c0 = c00 + (c10 - c00) * fy;
  const float c1 = c01 + (c11 - c01) * fy;
  return c0 + (c1 - c0) * fz;
}

// Trilinear value at p in patch `patch_id` from storage S. The texture storages filter in
// hardware at texel centres, with the same clamp to the sample grid.
template <AmrStorage S>
HV_HOST_DEVICE inline float amr_sample(const RenderParams& params, int32_t patch_id,
                                       const Vec3f& p) {
  const AmrPatchView& patch = params.step.patches[patch_id];
  if constexpr (S == AmrStorage::linear) {
    return amr_sample_linear(params.step, patch, p);
  } else {
#if defined(__CUDA_ARCH__)
    float f[3];
    for (int axis = 0; axis < 3; ++axis) {
      const float n = static_cast<float>(patch.dims[axis]);
      f[axis] =
          clamp_to((p[axis] - patch.origin[axis]) / patch.spacing[axis], 0.0f, n - 1.0f) + 0.5f;
    }
    if constexpr (S == AmrStorage::texture) {
      return tex3D<float>(
          static_cast<cudaTextureObject_t>(params.amr_textures.patch_textures[patch_id]), f[0],
          f[1], f[2]);
    } else {
      const AtlasCorner corner = params.amr_textures.atlas_corners[patch_id];
      return tex3D<float>(static_cast<cudaTextureObject_t>(params.amr_textures.atlas),
                          f[0] + corner.x, f[1] + corner.y, f[2] + corner.z);
    }
#else
    (void)patch;
    (void)p;
    return 0.0f;  // never reached: the texture storages exist only in device code
#endif
  }
}

// Central differences of the trilinear field, one sample spacing either side.
template <AmrStorage S>
HV_HOST_DEVICE inline Vec3f amr_gradient(const RenderParams& params, int32_t patch_id,
                                         const Vec3f& p) {
  const AmrPatchView& patch = params.step.patches[patch_id];
  Vec3f g;
  for (int axis = 0; axis < 3; ++axis) {
    Vec3f offset;
    offset[axis] = patch.spacing[axis];
    g[axis] = (amr_sample<S>(params, patch_id, p + offset) -
               amr_sample<S>(params, patch_id, p - offset)) /
              (2.0f * patch.spacing[axis]);
  }
  return g;
}

// The same central differences from one stencil where p and both neighbours along every axis
// lie inside the sample grid (no clamping): there the difference of two trilinear samples one
// spacing apart is the trilinear blend of the samples' own central differences, so the 32
// values around p's cell give all three components (the six samples of amr_gradient read 48
// with six times the addressing). Returns false elsewhere (amr_gradient then).
HV_HOST_DEVICE inline bool amr_gradient_stencil(const StepView& step, const AmrPatchView& patch,
                                                const Vec3f& p, Vec3f& gradient) {
  int32_t base[3];
  float frac[3];
  for (int axis = 0; axis < 3; ++axis) {
    const float f = (p[axis] - patch.origin[axis]) / patch.spacing[axis];
    if (!(f >= 1.0f && f + 1.0f < static_cast<float>(patch.dims[axis] - 1))) return false;
    base[axis] = static_cast<int32_t>(f);
    frac[axis] = f - static_cast<float>(base[axis]);
  }
  const int64_t stride[3] = {1, patch.dims[0], int64_t(patch.dims[0]) * patch.dims[1]};
  const float* v = step.amr_values.data() + patch.sample_offset + base[0] + base[1] * stride[1] +
                   int64_t(base[2]) * stride[2];
  for (int a = 0; a < 3; ++a) {
    const int b = a == 0 ? 1 : 0, c = a == 2 ? 1 : 2;  // the two other axes
    const int64_t sa = stride[a];
    float sum = 0.0f;
    for (int cb = 0; cb < 2; ++cb) {
      for (int cc = 0; cc < 2; ++cc) {
        const float w = (cb ? frac[b] : 1.0f - frac[b]) * (cc ? frac[c] : 1.0f - frac[c]);
        const float* q = v + cb * stride[b] + cc * stride[c];
        const float d0 = q[sa] - q[-sa];    // central difference at the cell's lower node
        const float d1 = q[2 * sa] - q[0];  // and at its upper node
        sum += w * (d0 + (d1 - d0) * frac[a]);
      }
    }
    gradient[a] = sum / (2.0f * patch.spacing[a]);
  }
  return true;
}

// The gradient the ray march shades with: amr_gradient's central differences, from one stencil
// where the linear storage allows (the CPU's); the texture storages, filtered in hardware, take
// the six samples. (The reference integrator keeps amr_gradient.)
template <AmrStorage S>
HV_HOST_DEVICE inline Vec3f amr_march_gradient(const RenderParams& params, int32_t patch_id,
                                               const Vec3f& p) {
  if constexpr (S == AmrStorage::linear) {
    Vec3f g;
    if (amr_gradient_stencil(params.step, params.step.patches[patch_id], p, g)) return g;
  }
  return amr_gradient<S>(params, patch_id, p);
}

// Ray step inside a patch: its smallest spacing over the samples per voxel of its level
// (coarse on level 0, fine on the finest level, linear in between).
HV_HOST_DEVICE inline float amr_step(const RenderParams& params, const AmrPatchView& patch) {
  float spp = params.fine_samples_per_voxel;
  if (params.max_level > 0) {
    const float w = static_cast<float>(patch.level) / static_cast<float>(params.max_level);
    spp =
        params.coarse_samples_per_voxel +
        (params.fine_samples_per_voxel - params.coarse_samples_per_voxel) * clamp_to(w, 0.0f, 1.0f);
  }
  const float h = min_of(patch.spacing.x, min_of(patch.spacing.y, patch.spacing.z));
  return h / max_of(spp, 1e-3f);
}

// Empty-space skipping (bricks: step_view.h, AmrRange): the brick of `patch` holding p and the
// world box of the positions that belong to it (sides on the sample grid's border extend to
// infinity: positions beyond clamp to the border). A position belongs to the brick of the cell
// amr_sample_linear takes for it, so the value sampled there lies in that brick's range,
// whatever the storage (hardware filtering blends the same eight values).
struct AmrBrick {
  AmrRange range;
  Box3f box;
};

HV_HOST_DEVICE inline AmrBrick amr_brick_at(const StepView& step, int32_t patch_id,
                                            const Vec3f& p) {
  const AmrPatchView& patch = step.patches[patch_id];
  int32_t brick[3], along[3];
  AmrBrick out;
  for (int axis = 0; axis < 3; ++axis) {
    const int32_t n = patch.dims[axis];
    along[axis] = amr_bricks_along(n);
    float f = (p[axis] - patch.origin[axis]) / patch.spacing[axis];
    f = clamp_to(f, 0.0f, static_cast<float>(n - 1));
    int32_t i = static_cast<int32_t>(f);
    if (i > n - 2) i = n - 2 < 0 ? 0 : n - 2;
    const int32_t b = min_of(i / kAmrBrickCells, along[axis] - 1);
    brick[axis] = b;
    const float lo = static_cast<float>(b * kAmrBrickCells);
    const float hi = static_cast<float>(min_of((b + 1) * kAmrBrickCells, n - 1));
    out.box.lo[axis] = b == 0 ? -INFINITY : patch.origin[axis] + lo * patch.spacing[axis];
    out.box.hi[axis] =
        b == along[axis] - 1 ? INFINITY : patch.origin[axis] + hi * patch.spacing[axis];
  }
  const uint64_t index = step.brick_starts[patch_id] + static_cast<uint64_t>(brick[0]) +
                         static_cast<uint64_t>(along[0]) *
                             (static_cast<uint64_t>(brick[1]) +
                              static_cast<uint64_t>(along[1]) * static_cast<uint64_t>(brick[2]));
  out.range = step.brick_ranges[index];
  return out;
}

// The patch of the KD leaf containing p, or -1 (outside the domain, or a leaf without AMR).
// Without a KD-tree the finest patch whose bounds contain p is searched linearly.
HV_HOST_DEVICE inline int32_t amr_patch_at(const StepView& step, const Vec3f& p) {
  if (!step.kd_nodes.empty()) {
    if (!step.domain.contains(p)) return -1;
    uint32_t node = 0;
    for (uint64_t depth = 0; depth < step.kd_nodes.size(); ++depth) {
      const KdNode n = step.kd_nodes[node];
      if (n.is_leaf()) {
        const uint32_t patch = n.patch_id();
        return patch == KdNode::kNoPatch || patch >= step.patches.size()
                   ? -1
                   : static_cast<int32_t>(patch);
      }
      node = static_cast<uint32_t>(n.child_or_tet) + (p[n.axis()] < n.split ? 0u : 1u);
    }
    return -1;
  }
  int32_t best = -1;
  for (uint64_t i = 0; i < step.patches.size(); ++i) {
    const AmrPatchView& patch = step.patches[i];
    if (patch.bounds.contains(p) && (best < 0 || patch.level > step.patches[best].level)) {
      best = static_cast<int32_t>(i);
    }
  }
  return best;
}

}  // namespace hv
