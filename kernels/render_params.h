// The POD parameters of one frame as every per-pixel entry point sees them (DESIGN.md
// decisions 1 and 2): the step, the camera, the transfer-function table, the shading model and
// the per-step acceleration structures, all spans and scalars so that the CUDA backend can copy
// the struct to the device unchanged. Built on the host by lib/render/renderer.cpp.
#pragma once

#include <cstdint>
#include <type_traits>

#include "core/hostdev.h"
#include "core/math.h"
#include "core/span.h"
#include "kernels/camera.h"
#include "kernels/step_view.h"

namespace hv {

// The three ray casting methods (docs/rendering.md); every entry point is templated on it.
enum class Method : int32_t {
  single_pass,  // Algorithm 2: hybrid KD-tree traversal with cell location (needs KD stage 2)
  multi_pass,   // Algorithm 3: peel the near-body boundary layers, AMR between them
  reference,    // exact point location, tiny uniform steps, no pre-integration (ground truth)
};

// Where the AMR samples are read from (paper section 7, Table 3): the step's amr_values by
// software trilinear interpolation (the CPU; the GPU's `linear`), one CUDA texture object per
// patch, or one packed 3D texture atlas with a one-texel gutter; the last two filter in
// hardware and exist only on the GPU. Every function that samples the AMR is templated on it, so
// no sample tests the storage.
enum class AmrStorage : int32_t { linear, texture, packed };

// A patch's corner in the packed atlas, in texels (exact: atlas sides stay below 2^21).
struct AtlasCorner {
  float x, y, z;
};

// The texture storages' device data (empty for linear): per patch its texture object, or its
// atlas corner and the one atlas object.
struct AmrTextures {
  Span<const uint64_t> patch_textures;    // AmrStorage::texture, index-parallel to step.patches
  Span<const AtlasCorner> atlas_corners;  // AmrStorage::packed, index-parallel to step.patches
  uint64_t atlas = 0;                     // AmrStorage::packed: the atlas texture object
};

// Transfer function as a table of `entries` evenly spaced over [tf_min, tf_min + (count-1) /
// scale]: entry i = (r, g, b, extinction per unit length) at scalar tf_min + i / scale, linear
// in between, clamped outside. `scale` = (count - 1) / (tf_max - tf_min).
struct TfView {
  Span<const Vec4f> entries;
  float tf_min = 0.0f;
  float scale = 1.0f;
  // Table coordinates ((s - tf_min) * scale) at or below which, and at or above which, every
  // entry's extinction is zero (lib/render/preintegration.cpp, make_tf_view): a segment whose
  // values all lie there adds nothing, so its ends need no shading (segment_clear). The
  // defaults claim no such range.
  float clear_below = -3.0e38f;
  float clear_above = 3.0e38f;
  // The entries where the table's piecewise-linear function bends (lib/render/preintegration.cpp,
  // find_tf_breaks): ascending, the first entry and the last included; between two consecutive
  // breaks every entry lies on the line through them, so a segment is cut only at breaks
  // (integrate_segment). break_below[i] is the index in `breaks` of the last break <= entry i.
  // Empty: every entry is a break.
  Span<const int32_t> breaks;
  Span<const int32_t> break_below;
};

// Constant-step pre-integration (docs/rendering.md): inside one AMR patch the march steps by
// one length, so the integral of such a segment is a function of its two end values alone. Per
// step length one table of size x size nodes over the scalar range [lo, lo + (size-1) / scale]
// holds it (node (i, j): front value at coordinate i, back value at j), built exactly on the
// host (lib/render/preintegration.cpp, build_step_table) and read by one bilinear lookup
// (integrate_step_table). A table is planes_per_table planes of size * size entries, row i
// (front) by column j (back):
//   plane 0: (E.rgb, opacity), E = int_0^1 L tau c T du, opacity = 1 - T(1)
//   plane 1 (lit frames): (E1.rgb, A1), E1 = int_0^1 u L tau c T du, A1 = int_0^1 u L tau T du
// so that a segment shaded D0 -> D1, S0 -> S1 (ShadeTerms at its ends) adds
//   D0 E + (D1 - D0) E1 + S0 opacity + (S1 - S0) A1.
// size 0: no tables, every segment integrated by integrate_segment.
struct StepTables {
  Span<const Vec4f> planes;         // every table, one after the other
  Span<const int32_t> patch_table;  // per step patch: its table, -1 for none
  int32_t size = 0;
  int32_t planes_per_table = 1;
  float lo = 0.0f;
  float scale = 1.0f;
  uint64_t generation = 0;  // changes when the tables do (the GPU backend re-uploads then)
};

// Blinn-Phong parameters (renderer.h Lighting), the light direction resolved to a unit world
// vector (a headlight already replaced by -forward).
struct ShadeParams {
  int32_t enabled = 0;
  Vec3f light_dir;
  float ambient = 0.0f, diffuse = 0.0f, specular = 0.0f, shininess = 1.0f;
};

// Bounding-volume hierarchy node (32 bytes). Leaf (count > 0): items[first .. first+count) of
// the item index array. Inner (count <= 0): children at nodes[first] and nodes[first + 1];
// in the tetrahedron BVH count = -1 - b marks a subtree of block b's tetrahedra only (0: mixed
// blocks, or a hierarchy without blocks). Root at index 0; an empty hierarchy has no nodes.
struct BvhNode {
  Box3f bounds;
  int32_t first = 0;
  int32_t count = 0;
};
static_assert(sizeof(BvhNode) == 32);

struct RenderParams {
  StepView step;
  AmrTextures amr_textures;  // the GPU's texture storages of step's AMR samples
  CameraView camera;
  TfView tf;
  ShadeParams shade;
  int32_t preintegration = 1;  // 1: exact segment integration; 0: one midpoint sample
  StepTables step_tables;      // the AMR march's regular steps (preintegration only)
  Vec4f background;            // premultiplied

  // Boundary triangles (multi-pass peeling) and all tetrahedra (reference point location).
  Span<const BvhNode> boundary_bvh;
  Span<const int32_t> boundary_items;
  Span<const BvhNode> tet_bvh;
  Span<const int32_t> tet_items;
  // Per tetrahedron, 1 where a tetrahedron of another block that beats it (the overlap rule,
  // kernels/block_select.h) may overlap it (their boxes meet); empty with one block. Only these
  // ask the BVH what takes over along the ray.
  Span<const uint8_t> tet_contested;
  // Tetrahedra containing the camera origin, at most one per block (multi-pass starts a
  // layer at the eye for each: the camera may sit inside near-body blocks).
  Span<const int32_t> camera_tets;

  // AMR sampling: samples per voxel on level 0 and on the finest level, linear in between.
  float coarse_samples_per_voxel = 10.0f;
  float fine_samples_per_voxel = 2.0f;
  int32_t max_level = 0;
  // Step of the cell-location probes where a KD leaf has tetrahedra but no AMR patch.
  float empty_step = 1.0f;
  float reference_step = 1.0f;
  // Every walk (cell walking, cell location, KD loop, AMR march) stops after this many steps.
  int32_t max_walk_steps = 1 << 20;
};
static_assert(std::is_trivially_copyable_v<RenderParams>);

// Per-ray counters, summed into FrameStats by the backend.
struct PixelStats {
  uint32_t nan_samples = 0;
  uint32_t steps = 0;
  uint32_t bound_hits = 0;
  uint32_t layers = 0;
};

// Front-to-back compositing state of one ray: premultiplied colour and transmittance, and the
// ray distance where the opacity first reached one half (for the depth image).
struct RayAccum {
  Vec3f color;
  float transmittance = 1.0f;
  float depth_t = -1.0f;  // < 0: not reached yet
};

// Rays stop once less than this fraction of the background would still show through.
constexpr float kOpaqueTransmittance = 1e-3f;

HV_HOST_DEVICE inline bool is_opaque(const RayAccum& acc) {
  return acc.transmittance < kOpaqueTransmittance;
}

// The value written for pixel (px, py): colour over the background, premultiplied, never NaN.
HV_HOST_DEVICE inline Vec4f finish_pixel(const RenderParams& params, const RayAccum& acc) {
  const float t = acc.transmittance;
  Vec4f out{acc.color.x + t * params.background.x, acc.color.y + t * params.background.y,
            acc.color.z + t * params.background.z, (1.0f - t) + t * params.background.w};
  if (!std::isfinite(out.x)) out.x = 0.0f;
  if (!std::isfinite(out.y)) out.y = 0.0f;
  if (!std::isfinite(out.z)) out.z = 0.0f;
  if (!std::isfinite(out.w)) out.w = 0.0f;
  return out;
}

// View-space depth of the pixel: +infinity when the opacity never reached one half.
HV_HOST_DEVICE inline float finish_depth(const RenderParams& params, const Ray& ray,
                                         const RayAccum& acc) {
  if (acc.depth_t < 0.0f) return INFINITY;
  return acc.depth_t * dot(ray.dir, params.camera.forward);
}

}  // namespace hv
