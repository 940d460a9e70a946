// Small near-body and AMR fixtures for the ray-casting tests, built in code: tetrahedra of
// Kuhn-split cubes (conforming across cubes), per-block connectivity and boundary triangles,
// analytic fields, AMR patches on one lattice and the hybrid KD-tree of lib/kdtree.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <map>
#include <vector>

#include "store/host_step.h"
#include "core/math.h"
#include "kdtree/kd_build.h"
#include "kernels/camera.h"
#include "kernels/render_params.h"
#include "kernels/tet_walk.h"
#include "mesh/hybrid_step.h"
#include "render/renderer.h"

namespace hv::test {

using Field = std::function<float(const Vec3f&)>;
using FieldGradient = std::function<Vec3f(const Vec3f&)>;

struct MeshBuilder {
  std::vector<Vec3f> vertices;
  std::vector<Tet> tets;
  std::vector<int32_t> blocks;

  int32_t add_vertex(const Vec3f& p) {
    vertices.push_back(p);
    return static_cast<int32_t>(vertices.size() - 1);
  }
  // Adds a tetrahedron, made positively oriented.
  void add_tet(int32_t a, int32_t b, int32_t c, int32_t d, int32_t block) {
    Tet t{{a, b, c, d}};
    if (orient3d(vertices[a], vertices[b], vertices[c], vertices[d]) < 0) std::swap(t.v[2], t.v[3]);
    tets.push_back(t);
    blocks.push_back(block);
  }
  // A box of nx*ny*nz cubes, each split into 6 tetrahedra around its main diagonal (Kuhn), which
  // conforms between neighbouring cubes; cubes where keep(i, j, k) is false are left out.
  void add_grid(const Vec3f& lo, const Vec3f& hi, int nx, int ny, int nz, int32_t block,
                const std::function<bool(int, int, int)>& keep = {}) {
    const int32_t base = static_cast<int32_t>(vertices.size());
    for (int k = 0; k <= nz; ++k)
      for (int j = 0; j <= ny; ++j)
        for (int i = 0; i <= nx; ++i)
          add_vertex({lo.x + (hi.x - lo.x) * float(i) / float(nx),
                      lo.y + (hi.y - lo.y) * float(j) / float(ny),
                      lo.z + (hi.z - lo.z) * float(k) / float(nz)});
    auto id = [&](int i, int j, int k) { return base + i + (nx + 1) * (j + (ny + 1) * k); };
    for (int k = 0; k < nz; ++k)
      for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
          if (keep && !keep(i, j, k)) continue;
          // The six monotone paths from corner (0,0,0) to (1,1,1).
          const int perms[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                   {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
          for (const auto& perm : perms) {
            int c[3] = {0, 0, 0};
            int32_t v[4];
            v[0] = id(i, j, k);
            for (int s = 0; s < 3; ++s) {
              c[perm[s]] = 1;
              v[s + 1] = id(i + c[0], j + c[1], k + c[2]);
            }
            add_tet(v[0], v[1], v[2], v[3], block);
          }
        }
  }
  // One cube split into 5 tetrahedra (a central one and four corners).
  void add_cube5(const Vec3f& lo, const Vec3f& hi, int32_t block) {
    int32_t v[8];
    for (int c = 0; c < 8; ++c)
      v[c] = add_vertex({(c & 1) ? hi.x : lo.x, (c & 2) ? hi.y : lo.y, (c & 4) ? hi.z : lo.z});
    add_tet(v[1], v[2], v[4], v[7], block);
    add_tet(v[0], v[1], v[2], v[4], block);
    add_tet(v[3], v[1], v[2], v[7], block);
    add_tet(v[5], v[1], v[4], v[7], block);
    add_tet(v[6], v[2], v[4], v[7], block);
  }
};

// Connectivity per block (face i opposite vertex i) and boundary triangles, outward CCW.
inline void connect(StepArrays& step) {
  std::map<std::array<int32_t, 4>, std::pair<int32_t, int32_t>> faces;  // (block, sorted ids)
  step.neighbors.assign(step.tets.size(), TetNeighbors{{-1, -1, -1, -1}});
  for (size_t t = 0; t < step.tets.size(); ++t) {
    for (int f = 0; f < 4; ++f) {
      int a, b, c;
      tet_face_vertices(f, a, b, c);
      std::array<int32_t, 3> ids{step.tets[t].v[a], step.tets[t].v[b], step.tets[t].v[c]};
      std::sort(ids.begin(), ids.end());
      const std::array<int32_t, 4> key{step.tet_block[t], ids[0], ids[1], ids[2]};
      auto it = faces.find(key);
      if (it == faces.end()) {
        faces[key] = {int32_t(t), f};
      } else {
        step.neighbors[t].n[f] = it->second.first;
        step.neighbors[it->second.first].n[it->second.second] = int32_t(t);
        faces.erase(it);
      }
    }
  }
  step.boundary.clear();
  for (const auto& [key, owner] : faces) {
    int a, b, c;
    tet_face_vertices(owner.second, a, b, c);
    const Tet& tet = step.tets[owner.first];
    step.boundary.push_back(BoundaryTriangle{{tet.v[a], tet.v[b], tet.v[c]}, owner.first});
  }
}

inline StepArrays make_step(const MeshBuilder& mesh, const Field& field,
                          const FieldGradient& gradient = {}) {
  StepArrays step;
  step.vertices = mesh.vertices;
  step.tets = mesh.tets;
  step.tet_block = mesh.blocks;
  for (const Vec3f& v : step.vertices) {
    step.vertex_values.push_back(field(v));
    if (gradient) step.vertex_gradients.push_back(gradient(v));
    step.domain.extend(v);
  }
  step.block_count = 0;
  for (int32_t b : step.tet_block) step.block_count = std::max(step.block_count, b + 1);
  connect(step);
  step.value_min = *std::min_element(step.vertex_values.begin(), step.vertex_values.end());
  step.value_max = *std::max_element(step.vertex_values.begin(), step.vertex_values.end());
  return step;
}

// A patch of level `level` whose cells cover `bounds` with n[axis] cells of size h, samples at
// the cell corners plus one ghost layer, values from the field.
inline void add_patch(StepArrays& step, const Box3f& bounds, int level, float h, const Field& field) {
  AmrPatchView patch;
  patch.bounds = bounds;
  patch.level = level;
  patch.spacing = {h, h, h};
  patch.origin = bounds.lo - Vec3f{h, h, h};
  for (int axis = 0; axis < 3; ++axis)
    patch.dims[axis] =
        static_cast<int32_t>(std::lround((bounds.hi[axis] - bounds.lo[axis]) / h)) + 3;
  patch.sample_offset = step.amr_values.size();
  for (int k = 0; k < patch.dims[2]; ++k)
    for (int j = 0; j < patch.dims[1]; ++j)
      for (int i = 0; i < patch.dims[0]; ++i)
        step.amr_values.push_back(field(patch.origin + Vec3f{float(i), float(j), float(k)} * h));
  step.patches.push_back(patch);
  step.domain.extend(bounds);
}

// The hybrid KD-tree of lib/kdtree (stage 1 by Algorithm 1 over an AmrHierarchy mirroring
// the step's patches, which must lie on one lattice with ratio 2; stage 2 over the tetrahedra).
inline void build_kd(StepArrays& step, int leaf_cells = 8) {
  AmrHierarchy amr;
  int32_t levels = 0;
  const AmrPatchView* root = nullptr;
  for (const AmrPatchView& p : step.patches) {
    levels = std::max(levels, p.level + 1);
    if (p.level == 0 && !root) root = &p;
  }
  if (root) {
    amr.origin = Vec3d(root->bounds.lo);
    amr.spacing = Vec3d(root->spacing);
    amr.refinement_ratios.assign(size_t(std::max(levels - 1, 0)), 2);
    for (const AmrPatchView& p : step.patches) {
      AmrPatch patch;
      patch.level = p.level;
      for (int axis = 0; axis < 3; ++axis) {
        const double h = double(p.spacing[axis]);
        patch.box.lo[axis] = int32_t(std::lround((p.bounds.lo[axis] - amr.origin[axis]) / h));
        patch.box.hi[axis] = int32_t(std::lround((p.bounds.hi[axis] - amr.origin[axis]) / h)) - 1;
      }
      amr.patches.push_back(std::move(patch));
    }
  }
  Box3f near_body;
  for (const Vec3f& v : step.vertices) near_body.extend(v);
  const KdStage1 stage1 = build_kd_stage1(amr, near_body);
  const KdStage2 stage2 =
      build_kd_stage2(stage1, make_span(step.vertices), make_span(step.tets), leaf_cells);
  step.kd_nodes = combine_kd_stages(stage1, stage2);
  step.domain = stage1.domain;
  fill_amr_bricks(step);
}

// A transfer function of `n` entries over [lo, hi] from per-value colour and extinction.
inline RenderSettings settings_for(Method method, float lo, float hi, int n,
                                   const std::function<Vec4f(float)>& entry) {
  RenderSettings settings;
  settings.method = method;
  settings.tf_min = lo;
  settings.tf_max = hi;
  for (int i = 0; i < n; ++i)
    settings.transfer_function.push_back(entry(lo + (hi - lo) * float(i) / float(n - 1)));
  settings.lighting.enabled = false;
  return settings;
}

// RMSE over linear RGBA and the PSNR it gives (peak 1).
inline double rmse(const FrameImage& a, const FrameImage& b) {
  double sum = 0.0;
  for (size_t i = 0; i < a.rgba.size(); ++i) {
    const Vec4f d = a.rgba[i] - b.rgba[i];
    sum += double(d.x) * d.x + double(d.y) * d.y + double(d.z) * d.z + double(d.w) * d.w;
  }
  return std::sqrt(sum / (4.0 * double(a.rgba.size())));
}
inline double psnr(const FrameImage& a, const FrameImage& b) {
  const double e = rmse(a, b);
  return e > 0.0 ? 20.0 * std::log10(1.0 / e) : 200.0;
}

inline bool all_finite(const FrameImage& image) {
  for (const Vec4f& p : image.rgba)
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z) || !std::isfinite(p.w))
      return false;
  return true;
}

// A small hybrid step, deterministic (the golden-image tests may freeze renders of it): a
// two-level AMR (level 0 h=0.5 over [-2,5]^3, level 1 h=0.25 over [-0.5,3.5]^3) under two
// overlapping near-body blocks ([0,3]^3 in 3x3x3 cubes; [1.5,3.5]x[0.5,2.5]^2 in 2x2x2), a
// smooth field with analytic gradients, the KD-tree with stage 2.
inline float hybrid_field(const Vec3f& p) {
  return 0.5f + 0.35f * std::sin(1.1f * p.x) * std::cos(0.7f * p.y) + 0.05f * p.z;
}
inline Vec3f hybrid_gradient(const Vec3f& p) {
  return {0.35f * 1.1f * std::cos(1.1f * p.x) * std::cos(0.7f * p.y),
          -0.35f * 0.7f * std::sin(1.1f * p.x) * std::sin(0.7f * p.y), 0.05f};
}
// `refine` multiplies every resolution (1: 216 + 48 cubes, AMR 14^3 and 16^3 cells).
inline StepArrays hybrid_fixture(int refine = 1) {
  MeshBuilder mesh;
  mesh.add_grid({0, 0, 0}, {3, 3, 3}, 3 * refine, 3 * refine, 3 * refine, 0);
  mesh.add_grid({1.5f, 0.5f, 0.5f}, {3.5f, 2.5f, 2.5f}, 2 * refine, 2 * refine, 2 * refine, 1);
  StepArrays step = make_step(mesh, hybrid_field, hybrid_gradient);
  const float h = 1.0f / float(refine);
  add_patch(step, Box3f{{-2, -2, -2}, {5, 5, 5}}, 0, 0.5f * h, hybrid_field);
  add_patch(step, Box3f{{-0.5f, -0.5f, -0.5f}, {3.5f, 3.5f, 3.5f}}, 1, 0.25f * h, hybrid_field);
  build_kd(step, 8);
  return step;
}
// Its camera and settings: 8 transfer-function entries, shading on.
inline CameraView hybrid_camera(int size) {
  return make_camera_view({8.0f, -5.0f, 6.0f}, {1.5f, 1.5f, 1.5f}, {0, 0, 1}, 40.0f, size, size);
}
inline RenderSettings hybrid_settings(Method method) {
  RenderSettings settings = settings_for(method, 0.1f, 0.9f, 8, [](float s) {
    const float x = (s - 0.1f) / 0.8f;
    return Vec4f{x, 0.3f + 0.4f * x * (1 - x), 1.0f - x, 0.05f + 0.6f * x * x};
  });
  settings.lighting.enabled = true;
  return settings;
}

}  // namespace hv::test
