// Tiny preprocessed steps built in code for the store tests: blocks of Kuhn-split cubes with
// their face connectivity and boundary, two variables, a two-patch AMR table and a two-stage
// KD-tree. Steps vary the way real series do: a rigidly moving block, a block with blanked
// cells, a deforming block, and a block whose point count changes.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "store/store_delta.h"
#include "store/store_types.h"

namespace hv::test {

// A scratch directory removed at scope exit.
struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& name) {
    path = std::filesystem::temp_directory_path() /
           ("hv_test_" + name + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    if (std::getenv("HV_TEST_KEEP") != nullptr) return;  // to look at what a failing test left
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string str(const std::string& child = {}) const {
    return child.empty() ? path.string() : (path / child).string();
  }
};

// Face connectivity by sorted face keys (face i opposite vertex i) and the unshared faces.
inline void connect_block(StepBlock& block) {
  std::map<std::array<int32_t, 3>, std::pair<int32_t, int32_t>> faces;  // key -> (tet, face)
  block.neighbors.assign(block.tets.size(), TetNeighbors{{-1, -1, -1, -1}});
  for (size_t t = 0; t < block.tets.size(); ++t) {
    for (int f = 0; f < 4; ++f) {
      std::array<int32_t, 3> key{};
      int k = 0;
      for (int v = 0; v < 4; ++v) {
        if (v != f) key[k++] = block.tets[t].v[v];
      }
      std::sort(key.begin(), key.end());
      auto [it, inserted] = faces.emplace(key, std::make_pair(int32_t(t), f));
      if (!inserted) {
        block.neighbors[t].n[f] = it->second.first;
        block.neighbors[it->second.first].n[it->second.second] = int32_t(t);
        faces.erase(it);
      }
    }
  }
  block.boundary.clear();
  for (size_t t = 0; t < block.tets.size(); ++t) {
    for (int f = 0; f < 4; ++f) {
      if (block.neighbors[t].n[f] >= 0) continue;
      BoundaryTriangle tri{};
      int k = 0;
      for (int v = 0; v < 4; ++v) {
        if (v != f) tri.v[k++] = block.tets[t].v[v];
      }
      tri.tet = int32_t(t);
      block.boundary.push_back(tri);
    }
  }
}

// n^3 cubes of size h at `origin`, six tets each; cells listed in `blanked` are left out.
inline StepBlock cube_block(const std::string& name, int n, Vec3f origin, float h,
                            const std::vector<int>& blanked = {}) {
  StepBlock block;
  block.name = name;
  const int np = n + 1;
  for (int k = 0; k < np; ++k)
    for (int j = 0; j < np; ++j)
      for (int i = 0; i < np; ++i) block.positions.push_back(origin + Vec3f(i * h, j * h, k * h));
  block.source_point_count = block.positions.size();
  auto id = [&](int i, int j, int k) { return int32_t(i + np * (j + np * k)); };
  static const int kKuhn[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  int cell = 0;
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i, ++cell) {
        if (std::find(blanked.begin(), blanked.end(), cell) != blanked.end()) continue;
        block.cell_type_counts[12] += 1;
        for (const auto& order : kKuhn) {
          int c[3] = {i, j, k};
          Tet t{};
          t.v[0] = id(c[0], c[1], c[2]);
          for (int s = 0; s < 3; ++s) {
            c[order[s]] += 1;
            t.v[s + 1] = id(c[0], c[1], c[2]);
          }
          block.tets.push_back(t);
        }
      }
    }
  }
  connect_block(block);
  return block;
}

inline RigidTransform rotation_z(double angle, Vec3d shift) {
  RigidTransform t;
  const double c = std::cos(angle), s = std::sin(angle);
  t.rotation = {c, -s, 0, s, c, 0, 0, 0, 1};
  t.translation = {shift.x, shift.y, shift.z};
  return t;
}

inline StepVariable make_variable(const std::vector<StepBlock>& blocks, double phase,
                                  bool gradients) {
  StepVariable var;
  for (const StepBlock& b : blocks) {
    for (const Vec3f& p : b.positions) {
      var.vertex_values.push_back(float(std::sin(p.x + phase) + p.y * p.z));
      if (gradients) var.vertex_gradients.push_back(Vec3f(float(std::cos(p.x + phase)), p.z, p.y));
    }
  }
  // Two 3x3x3-sample patches, level 0 and 1.
  for (int level = 0; level < 2; ++level) {
    AmrPatchView patch{};
    patch.origin = Vec3f(float(level), 0, 0);
    patch.spacing = Vec3f(0.5f, 0.5f, 0.5f);
    patch.bounds.lo = patch.origin;
    patch.bounds.hi = patch.origin + Vec3f(1, 1, 1);
    patch.dims[0] = patch.dims[1] = patch.dims[2] = 3;
    patch.level = level;
    patch.sample_offset = var.amr_values.size();
    var.patches.push_back(patch);
    for (int s = 0; s < 27; ++s) var.amr_values.push_back(float(level * 100 + s + phase));
  }
  compute_value_range(var);
  return var;
}

// Store step `step` of the fixture series (0..3).
inline StepProduct fixture_step(int step) {
  StepProduct p;
  p.step = step;
  p.source_index = 10 + 2 * step;
  p.time = 0.25 * step;
  // rotor: a rigid motion of its step-0 positions
  StepBlock rotor = cube_block("rotor", 2, Vec3f(-1, -1, 0), 1.0f);
  if (step > 0) {
    rotor.transform = rotation_z(0.3 * step, Vec3d(0.1 * step, 0, 0.05));
    rotor.positions = apply_rigid(rotor.transform, rotor.positions);
    rotor.position_mode = PositionMode::rigid;
  }
  // stator: static, cells blanked from step 1 on
  std::vector<int> blanked;
  if (step >= 1) blanked = {3};
  if (step >= 2) blanked = {3, 5, 6};
  StepBlock stator = cube_block("stator", 2, Vec3f(3, 0, 0), 0.5f, blanked);
  // flap: deforms
  StepBlock flap = cube_block("flap", 1, Vec3f(0, 3, 0), 1.0f);
  for (size_t i = 0; i < flap.positions.size(); ++i) {
    flap.positions[i].z += 0.01f * float(step * (int(i) % 3));
  }
  // refined: its point count changes at step 2
  StepBlock refined = cube_block("refined", step >= 2 ? 2 : 1, Vec3f(0, 0, 3), 0.5f);
  p.blocks = {rotor, stator, flap, refined};
  p.variables.push_back(make_variable(p.blocks, 0.1 * step, true));
  p.variables.push_back(make_variable(p.blocks, 1.0 + 0.2 * step, false));
  // KD stage 1: root split at x = 1, leaves on patch 0 and 1; stage 2 splits the right leaf.
  p.kd_stage1.domain.lo = Vec3f(0, 0, 0);
  p.kd_stage1.domain.hi = Vec3f(2, 1, 1);
  p.kd_stage1.nodes = {{1.0f, KdNode::pack(0, 0), 1},
                       {0.0f, KdNode::pack(KdNode::kLeaf, 0), -1},
                       {0.0f, KdNode::pack(KdNode::kLeaf, 1), -1}};
  p.kd_stage2.grafted_leaves = {2};
  p.kd_stage2.grafted_roots = {{0.5f, KdNode::pack(1, 1), 3}};
  p.kd_stage2.nodes = {{0.0f, KdNode::pack(KdNode::kLeaf, 1), 0},
                       {0.0f, KdNode::pack(KdNode::kLeaf, 1), int32_t(step)}};
  p.domain = step_domain(p);
  p.counters.gradient_fallbacks = uint64_t(step);
  return p;
}

}  // namespace hv::test

#include "store/manifest.h"
#include "store/store_writer.h"

namespace hv::test {

inline constexpr uint64_t kFixtureFingerprint = 0x1234abcd5678ef00ull;

// Writes the fixture steps 0..step_count-1 as a store, the way hv-preprocess lays one out.
inline Manifest write_fixture_store(const std::string& dir, int step_count, Codec codec) {
  const PreparedStore prepared = prepare_store_directory(dir, StoreOpenMode::force, "tests");
  const StoreWriter writer(dir, kFixtureFingerprint, codec);
  const StepProduct base = fixture_step(0);
  Manifest m;
  m.source = "fixture";
  m.created_by = "tests";
  m.fingerprint = kFixtureFingerprint;
  m.variables = {{"pressure", "point"}, {"density", "cell"}};
  for (const StepBlock& b : base.blocks) {
    m.blocks.push_back({b.name, b.positions.size(), b.tets.size() / 6, b.tets.size()});
  }
  m.amr_levels = 2;
  m.amr_patches = 2;
  m.domain = base.domain;
  m.base = writer.write_base(base);
  for (int s = 0; s < step_count; ++s) {
    const StepProduct step = fixture_step(s);
    m.steps.push_back({s, step.source_index, step.time, writer.write_step(step, base)});
  }
  writer.finish(m);
  return m;
}

}  // namespace hv::test
