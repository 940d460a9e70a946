// A small hybrid step built in code for the CPU-against-GPU image tests: a two-level AMR with
// an analytic cell-centred field and two overlapping near-body blocks of hexahedra, put
// through the real geometry pipeline (tetrahedralize, connectivity, boundary, gradients, AMR
// samples with ghosts, both KD-tree stages).
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "../fixtures/hex_grid.h"
#include "amr/patch_samples.h"
#include "kdtree/kd_build.h"
#include "mesh/connectivity.h"
#include "mesh/gradients.h"
#include "mesh/hybrid_step.h"
#include "mesh/tetrahedralize.h"
#include "render/renderer.h"
#include "store/host_step.h"

namespace hv::test {

inline float fixture_field(double x, double y, double z) {
  return static_cast<float>(0.5 + 0.4 * std::sin(6.0 * x) * std::cos(5.0 * y) + 0.3 * z);
}

inline NearBodyBlock hex_block(const std::string& name, Vec3d lo, Vec3d hi, int n) {
  NearBodyBlock block = test::hex_grid(name, n, n, n, [&](int i, int j, int k) {
    return lo + (hi - lo) * Vec3d(double(i) / n, double(j) / n, double(k) / n);
  });
  DataArray values{"f", Association::point, 1, {}};
  for (const Vec3d& p : block.points) values.values.push_back(fixture_field(p.x, p.y, p.z));
  block.arrays.push_back(values);
  return block;
}

// `scale` multiplies the resolution of every grid (1: the tests; larger: bench_gpu_render).
inline AmrHierarchy two_level_amr(int scale = 1) {
  AmrHierarchy amr;
  amr.origin = {0, 0, 0};
  const double h0 = 1.0 / (16.0 * scale);
  amr.spacing = {h0, h0, h0};
  amr.refinement_ratios = {2};
  auto patch = [&](int level, IndexBox box) {
    AmrPatch p;
    p.level = level;
    p.box = box;
    const Vec3d h = amr.level_spacing(level);
    DataArray values{"f", Association::cell, 1, {}};
    for (int k = box.lo[2]; k <= box.hi[2]; ++k)
      for (int j = box.lo[1]; j <= box.hi[1]; ++j)
        for (int i = box.lo[0]; i <= box.hi[0]; ++i)
          values.values.push_back(fixture_field((i + 0.5) * h.x, (j + 0.5) * h.y, (k + 0.5) * h.z));
    p.arrays.push_back(values);
    amr.patches.push_back(p);
  };
  // Level 0 in patches of at most 16^3 cells (as real hierarchies are tiled); two fine patches.
  const int n0 = 16 * scale, tile = 16;
  for (int k = 0; k < n0; k += tile)
    for (int j = 0; j < n0; j += tile)
      for (int i = 0; i < n0; i += tile)
        patch(0, {{i, j, k},
                  {std::min(i + tile, n0) - 1, std::min(j + tile, n0) - 1,
                   std::min(k + tile, n0) - 1}});
  const int s = scale;
  patch(1, {{4 * s, 4 * s, 4 * s}, {20 * s - 1, 20 * s - 1, 20 * s - 1}});
  patch(1, {{20 * s, 8 * s, 8 * s}, {28 * s - 1, 16 * s - 1, 16 * s - 1}});
  return amr;
}

// The step as the renderer sees it.
inline StepArrays render_fixture_step(int scale = 1) {
  std::vector<NearBodyBlock> blocks = {
      hex_block("a", {0.30, 0.30, 0.30}, {0.60, 0.60, 0.60}, 5 * scale),
      hex_block("b", {0.45, 0.40, 0.35}, {0.75, 0.70, 0.65}, 4 * scale)};
  StepArrays host;
  host.field = "f";
  for (size_t b = 0; b < blocks.size(); ++b) {
    const TetBlock tb = tetrahedralize(blocks[b]);
    const auto neighbors = build_connectivity(tb.tets, tb.points.size(), blocks[b].name);
    const auto boundary = boundary_triangles(tb.tets, neighbors);
    const auto values = extend_to_steiner_points(tb, blocks[b], blocks[b].arrays[0].values);
    const auto gradients =
        vertex_gradients(tb.points, build_vertex_adjacency(tb.tets, tb.points.size()), values);
    const auto vertex_base = static_cast<int32_t>(host.vertices.size());
    const auto tet_base = static_cast<int32_t>(host.tets.size());
    for (const Vec3d& p : tb.points) host.vertices.push_back(Vec3f(p));
    host.vertex_values.insert(host.vertex_values.end(), values.begin(), values.end());
    host.vertex_gradients.insert(host.vertex_gradients.end(), gradients.begin(), gradients.end());
    for (size_t t = 0; t < tb.tets.size(); ++t) {
      Tet tet = tb.tets[t];
      TetNeighbors n = neighbors[t];
      for (int k = 0; k < 4; ++k) {
        tet.v[k] += vertex_base;
        if (n.n[k] >= 0) n.n[k] += tet_base;
      }
      host.tets.push_back(tet);
      host.neighbors.push_back(n);
      host.tet_block.push_back(static_cast<int32_t>(b));
    }
    for (BoundaryTriangle tri : boundary) {
      for (int k = 0; k < 3; ++k) tri.v[k] += vertex_base;
      tri.tet += tet_base;
      host.boundary.push_back(tri);
    }
  }
  host.block_count = static_cast<int32_t>(blocks.size());
  const AmrHierarchy amr = two_level_amr(scale);
  host.patches = layout_patches(amr, Association::cell);
  host.amr_values = gather_patch_samples(amr, host.patches, "f");
  Box3f near_box;
  for (const Vec3f& v : host.vertices) near_box.extend(v);
  const KdStage1 stage1 = build_kd_stage1(amr, near_box);
  const KdStage2 stage2 =
      build_kd_stage2(stage1, make_span(host.vertices), make_span(host.tets), 16);
  host.kd_nodes = combine_kd_stages(stage1, stage2);
  host.domain = stage1.domain;
  host.value_min = 1e30f;
  host.value_max = -1e30f;
  for (float v : host.vertex_values) {
    host.value_min = std::min(host.value_min, v);
    host.value_max = std::max(host.value_max, v);
  }
  for (float v : host.amr_values) {
    host.value_min = std::min(host.value_min, v);
    host.value_max = std::max(host.value_max, v);
  }
  return host;
}

inline RenderSettings fixture_settings(Method method) {
  RenderSettings settings;
  settings.method = method;
  settings.tf_min = -0.3f;
  settings.tf_max = 1.4f;
  for (int i = 0; i < 64; ++i) {
    const float t = static_cast<float>(i) / 63.0f;
    settings.transfer_function.push_back(
        {t, 0.4f + 0.5f * std::sin(6.0f * t) * std::sin(6.0f * t), 1.0f - t, 6.0f * t * t});
  }
  return settings;
}

inline CameraView fixture_camera(int size) {
  return make_camera_view({1.9f, -1.2f, 1.4f}, {0.5f, 0.5f, 0.5f}, {0, 0, 1}, 32.0f, size, size);
}

}  // namespace hv::test
