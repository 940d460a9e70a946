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
