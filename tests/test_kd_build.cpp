// Hybrid KD-tree: stage-1 leaves disjoint, covering the domain, each pointing at the finest
// patch there; stage-2 leaves holding fewer than the threshold, starting inside themselves;
// the near-body-only tree; combine_kd_stages.
#include <algorithm>
#include <random>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "hex_grid.h"
#include "kdtree/kd_build.h"
#include "mesh/tetrahedralize.h"

using namespace hv;

namespace {

struct Leaf {
  uint32_t node;
  Box3f box;
};

void collect_leaves(const std::vector<KdNode>& nodes, uint32_t node, const Box3f& box,
                    std::vector<Leaf>& out, int depth = 0) {
  REQUIRE(depth < 200);
  REQUIRE(node < nodes.size());
  const KdNode& n = nodes[node];
  if (n.is_leaf()) {
    out.push_back({node, box});
    return;
  }
  const int axis = static_cast<int>(n.axis());
  // The split lies strictly inside the node (at least a slab each side).
  REQUIRE(n.split > box.lo[axis]);
  REQUIRE(n.split < box.hi[axis]);
  Box3f left = box, right = box;
  left.hi[axis] = n.split;
  right.lo[axis] = n.split;
  collect_leaves(nodes, static_cast<uint32_t>(n.child_or_tet), left, out, depth + 1);
  collect_leaves(nodes, static_cast<uint32_t>(n.child_or_tet) + 1, right, out, depth + 1);
}

double volume(const Box3f& b) {
  const Vec3f s = b.size();
  return double(s.x) * s.y * s.z;
}

double overlap_volume(const Box3f& a, const Box3f& b) {
  double v = 1.0;
  for (int axis = 0; axis < 3; ++axis)
    v *= std::max(
        0.0, double(std::min(a.hi[axis], b.hi[axis])) - double(std::max(a.lo[axis], b.lo[axis])));
  return v;
}

// The finest patch whose box holds point p, or kNoPatch.
uint32_t finest_patch_at(const AmrHierarchy& amr, const Vec3f& p) {
  uint32_t best = KdNode::kNoPatch;
  int32_t best_level = -1;
  for (size_t i = 0; i < amr.patches.size(); ++i) {
    const Box3d b = amr.patch_bounds(amr.patches[i]);
    const Box3f box{Vec3f(b.lo), Vec3f(b.hi)};
    if (box.contains(p) && amr.patches[i].level > best_level) {
      best = static_cast<uint32_t>(i);
      best_level = amr.patches[i].level;
    }
  }
  return best;
}

// Leaves tile the domain without overlap, and each leaf lies wholly in its patch with no
// finer patch inside it.
void check_stage1(const AmrHierarchy& amr, const KdStage1& stage1, std::vector<Leaf>& leaves) {
  leaves.clear();
  collect_leaves(stage1.nodes, 0, stage1.domain, leaves);
  double total = 0.0;
  for (size_t i = 0; i < leaves.size(); ++i) {
    total += volume(leaves[i].box);
    REQUIRE(volume(leaves[i].box) > 0.0);
    for (size_t j = i + 1; j < leaves.size(); ++j)
      REQUIRE(overlap_volume(leaves[i].box, leaves[j].box) == 0.0);
  }
  REQUIRE(total == Approx(volume(stage1.domain)).epsilon(1e-9));
  for (const Leaf& leaf : leaves) {
    const KdNode& node = stage1.nodes[leaf.node];
    REQUIRE(node.child_or_tet == -1);
    const uint32_t patch = node.patch_id();
    REQUIRE(patch == finest_patch_at(amr, leaf.box.center()));
    if (patch == KdNode::kNoPatch) continue;
    const Box3d pb = amr.patch_bounds(amr.patches[patch]);
    for (int a = 0; a < 3; ++a) {
      REQUIRE(leaf.box.lo[a] >= float(pb.lo[a]));
      REQUIRE(leaf.box.hi[a] <= float(pb.hi[a]));
    }
    for (const AmrPatch& other : amr.patches) {
      if (other.level <= amr.patches[patch].level) continue;
      const Box3d ob = amr.patch_bounds(other);
      REQUIRE(overlap_volume(leaf.box, Box3f{Vec3f(ob.lo), Vec3f(ob.hi)}) == 0.0);
    }
  }
}

AmrPatch make_patch(int32_t level, IndexBox box) {
  AmrPatch patch;
  patch.level = level;
  patch.box = box;
  return patch;
}

// Three levels: level 0 has an L-shaped cover with a hole in its bounding box; two touching
// level-1 patches and one apart; a level-2 patch inside the first level-1 patch.
AmrHierarchy three_levels() {
  AmrHierarchy amr;
  amr.origin = {-4, -2, 0};
  amr.spacing = {1, 1, 1};
  amr.refinement_ratios = {2, 2};
  amr.patches = {make_patch(0, {{0, 0, 0}, {7, 7, 7}}),   make_patch(0, {{8, 0, 0}, {15, 7, 3}}),
                 make_patch(1, {{2, 2, 2}, {5, 5, 5}}),   make_patch(1, {{6, 2, 2}, {9, 5, 5}}),
                 make_patch(1, {{20, 0, 0}, {27, 7, 5}}), make_patch(2, {{8, 8, 8}, {11, 11, 11}})};
  return amr;
}

}  // namespace

TEST_CASE("stage 1 partitions the AMR into leaves of the finest patch", "[kd_build]") {
  const AmrHierarchy amr = three_levels();
  const KdStage1 stage1 = build_kd_stage1(amr);
  REQUIRE(stage1.domain.lo == Vec3f(-4, -2, 0));
  REQUIRE(stage1.domain.hi == Vec3f(12, 6, 8));
  std::vector<Leaf> leaves;
  check_stage1(amr, stage1, leaves);
  // Every patch is reached by some leaf, and the hole of level 0 is a kNoPatch leaf.
  for (uint32_t p = 0; p < amr.patches.size(); ++p)
    REQUIRE(std::any_of(leaves.begin(), leaves.end(),
                        [&](const Leaf& l) { return stage1.nodes[l.node].patch_id() == p; }));
  REQUIRE(std::any_of(leaves.begin(), leaves.end(), [&](const Leaf& l) {
    return stage1.nodes[l.node].patch_id() == KdNode::kNoPatch;
  }));
}

TEST_CASE("stage 1 splits where it cuts no patch", "[kd_build]") {
  // Two level-0 patches side by side: one split, on their shared face, and two leaves.
  AmrHierarchy amr;
  amr.patches = {make_patch(0, {{0, 0, 0}, {3, 3, 3}}), make_patch(0, {{4, 0, 0}, {5, 3, 3}})};
  const KdStage1 stage1 = build_kd_stage1(amr);
  REQUIRE(stage1.nodes.size() == 3);
  REQUIRE(stage1.nodes[0].axis() == 0);
  REQUIRE(stage1.nodes[0].split == 4.0f);
  REQUIRE(stage1.nodes[0].child_or_tet == 1);
  REQUIRE(stage1.nodes[1].patch_id() == 0);
  REQUIRE(stage1.nodes[2].patch_id() == 1);
}

TEST_CASE("stage 1 takes the plane that cuts fewest patches, not the middle", "[kd_build]") {
  // Level 1 (0.5 wide cells): A below y = 10, B and C above it, split at x = 10. The plane
  // y = 10 cuts nothing; x = 10 would cut A, x = 20 would cut C.
  AmrHierarchy amr;
  amr.refinement_ratios = {2};
  amr.patches = {make_patch(0, {{0, 0, 0}, {15, 15, 15}}), make_patch(1, {{0, 0, 0}, {19, 9, 31}}),
                 make_patch(1, {{0, 10, 0}, {9, 31, 31}}),
                 make_patch(1, {{10, 10, 0}, {31, 31, 31}})};
  const KdStage1 stage1 = build_kd_stage1(amr);
  REQUIRE(stage1.nodes[0].axis() == 1);
  REQUIRE(stage1.nodes[0].split == 5.0f);
  std::vector<Leaf> leaves;
  check_stage1(amr, stage1, leaves);
  // A, B, C and the uncovered corner x >= 10, y < 5 that keeps the level-0 patch.
  REQUIRE(leaves.size() == 4);
}

TEST_CASE("stage 1 holds on random nested hierarchies", "[kd_build]") {
  std::mt19937 rng(17);
  for (int trial = 0; trial < 10; ++trial) {
    AmrHierarchy amr;
    amr.spacing = {0.5, 0.25, 1.0};
    amr.refinement_ratios = {2, 2};
    amr.patches = {make_patch(0, {{0, 0, 0}, {15, 15, 15}})};
    // Random non-overlapping patches on levels 1 and 2, each inside the level below.
    for (int32_t level = 1; level <= 2; ++level) {
      const int32_t extent = 16 << level;
      std::uniform_int_distribution<int32_t> corner(0, extent - 4);
      std::uniform_int_distribution<int32_t> size(2, 10);
      for (int attempt = 0; attempt < 40; ++attempt) {
        IndexBox box;
        for (int a = 0; a < 3; ++a) {
          box.lo[a] = corner(rng);
          box.hi[a] = std::min(extent - 1, box.lo[a] + size(rng));
        }
        bool ok = true;
        bool inside = level == 1;
        for (const AmrPatch& p : amr.patches) {
          if (p.level == level && !p.box.intersect(box).empty()) ok = false;
          if (p.level == level - 1 && p.box.contains(box.coarsened(2))) inside = true;
        }
        if (ok && inside) amr.patches.push_back(make_patch(level, box));
      }
    }
    const KdStage1 stage1 = build_kd_stage1(amr);
    std::vector<Leaf> leaves;
    INFO("trial " << trial << ", " << amr.patches.size() << " patches");
    check_stage1(amr, stage1, leaves);
  }
}

TEST_CASE("a near-body grid beyond the AMR, or without one, gets a tree too", "[kd_build]") {
  const Box3f body{{-1, -1, -1}, {1, 1, 1}};
  const KdStage1 alone = build_kd_stage1(AmrHierarchy{}, body);
  REQUIRE(alone.nodes.size() == 1);
  REQUIRE(alone.nodes[0].is_leaf());
  REQUIRE(alone.nodes[0].patch_id() == KdNode::kNoPatch);
  REQUIRE(alone.domain.lo == body.lo);
  REQUIRE(alone.domain.hi == body.hi);

  const AmrHierarchy amr = three_levels();
  const Box3f beyond{{-6, 0, 1}, {13, 3, 9}};  // sticks out in -x, +x and +z
  const KdStage1 stage1 = build_kd_stage1(amr, beyond);
  REQUIRE(stage1.domain.lo == Vec3f(-6, -2, 0));
  REQUIRE(stage1.domain.hi == Vec3f(13, 6, 9));
  std::vector<Leaf> leaves;
  check_stage1(amr, stage1, leaves);
  // The same leaves as without the body inside the AMR box, plus one per outside slab.
  const KdStage1 plain = build_kd_stage1(amr);
  std::vector<Leaf> plain_leaves;
  collect_leaves(plain.nodes, 0, plain.domain, plain_leaves);
  REQUIRE(leaves.size() == plain_leaves.size() + 3);
}

namespace {

// A small tetrahedral block: n^3 unit-ish hexahedra placed at `corner`, tetrahedralized.
TetBlock cube_block(int n, const Vec3d& corner, double h) {
  return tetrahedralize(test::hex_grid(
      "body", n, n, n, [&](int i, int j, int k) { return corner + Vec3d(i, j, k) * h; }));
}

}  // namespace

TEST_CASE("stage 2 leaves hold fewer than the threshold and start inside", "[kd_build]") {
  const AmrHierarchy amr = three_levels();
  // The body straddles several stage-1 leaves of levels 0 to 2.
  const TetBlock body = cube_block(8, {-2.3, -1.1, 1.2}, 0.55);
  std::vector<Vec3f> vertices;
  for (const Vec3d& p : body.points) vertices.push_back(Vec3f(p));
  Box3f body_box;
  for (const Vec3f& v : vertices) body_box.extend(v);
  const KdStage1 stage1 = build_kd_stage1(amr, body_box);
  const int leaf_cells = 16;
  const KdStage2 stage2 =
      build_kd_stage2(stage1, make_span(vertices), make_span(body.tets), leaf_cells);
  REQUIRE(stage2.grafted_leaves.size() > 3);
  REQUIRE(stage2.grafted_roots.size() == stage2.grafted_leaves.size());
  const std::vector<KdNode> nodes = combine_kd_stages(stage1, stage2);
  REQUIRE(nodes.size() == stage1.nodes.size() + stage2.nodes.size());

  std::vector<Leaf> stage1_leaves;
  check_stage1(amr, stage1, stage1_leaves);
  std::vector<Leaf> leaves;
  collect_leaves(nodes, 0, stage1.domain, leaves);
  REQUIRE(leaves.size() > stage1_leaves.size());

  // Assign each centroid to its combined leaf by descent, as the renderer will.
  std::vector<int> held(nodes.size(), 0);
  auto centroid = [&](int32_t t) {
    Vec3f c;
    for (int32_t v : body.tets[static_cast<size_t>(t)].v) c += vertices[static_cast<size_t>(v)];
    return c * 0.25f;
  };
  auto tet_box = [&](int32_t t) {
    Box3f box;
    for (int32_t v : body.tets[static_cast<size_t>(t)].v)
      box.extend(vertices[static_cast<size_t>(v)]);
    return box;
  };
  auto descend = [&](const Vec3f& p) {
    uint32_t n = 0;
    while (!nodes[n].is_leaf())
      n = static_cast<uint32_t>(nodes[n].child_or_tet) +
          (p[static_cast<int>(nodes[n].axis())] < nodes[n].split ? 0 : 1);
    return n;
  };
  for (size_t t = 0; t < body.tets.size(); ++t) ++held[descend(centroid(static_cast<int32_t>(t)))];

  double total = 0.0;
  for (size_t i = 0; i < leaves.size(); ++i) {
    total += volume(leaves[i].box);
    const KdNode& node = nodes[leaves[i].node];
    REQUIRE(held[leaves[i].node] < leaf_cells);
    // Each leaf keeps the patch of the stage-1 leaf it came from: the finest one there.
    REQUIRE(node.patch_id() == finest_patch_at(amr, leaves[i].box.center()));
    if (held[leaves[i].node] == 0) {
      // No centroid here: the start is a tetrahedron reaching in, or -1 when none does.
      bool reached = false;
      for (size_t t = 0; t < body.tets.size(); ++t)
        reached |= overlap_volume(tet_box(static_cast<int32_t>(t)), leaves[i].box) > 0.0;
      REQUIRE(reached == (node.child_or_tet >= 0));
      if (reached) REQUIRE(overlap_volume(tet_box(node.child_or_tet), leaves[i].box) > 0.0);
      continue;
    }
    REQUIRE(node.child_or_tet >= 0);
    const Vec3f c = centroid(node.child_or_tet);
    REQUIRE(leaves[i].box.contains(c));
    REQUIRE(descend(c) == leaves[i].node);
  }
  REQUIRE(total == Approx(volume(stage1.domain)).epsilon(1e-6));

  // Without stage 2 the combination is stage 1; a threshold below 2 is refused.
  REQUIRE(combine_kd_stages(stage1, KdStage2{}).size() == stage1.nodes.size());
  REQUIRE_THROWS_AS(build_kd_stage2(stage1, make_span(vertices), make_span(body.tets), 1), Error);
}

TEST_CASE("stage 2 on a near-body-only step subdivides its single leaf", "[kd_build]") {
  const TetBlock body = cube_block(6, {0, 0, 0}, 1.0);
  std::vector<Vec3f> vertices;
  for (const Vec3d& p : body.points) vertices.push_back(Vec3f(p));
  const KdStage1 stage1 = build_kd_stage1(AmrHierarchy{}, Box3f{{0, 0, 0}, {6, 6, 6}});
  const KdStage2 stage2 = build_kd_stage2(stage1, make_span(vertices), make_span(body.tets), 4);
  REQUIRE(stage2.grafted_leaves == std::vector<uint32_t>{0});
  const std::vector<KdNode> nodes = combine_kd_stages(stage1, stage2);
  std::vector<Leaf> leaves;
  collect_leaves(nodes, 0, stage1.domain, leaves);
  // About tets / (threshold / 2) leaves; at least tets / threshold.
  REQUIRE(leaves.size() * 4 >= body.tets.size());
  std::vector<int32_t> starts;
  for (const Leaf& l : leaves) {
    REQUIRE(nodes[l.node].patch_id() == KdNode::kNoPatch);
    REQUIRE(nodes[l.node].child_or_tet >= 0);
    starts.push_back(nodes[l.node].child_or_tet);
  }
  std::sort(starts.begin(), starts.end());
  REQUIRE(std::adjacent_find(starts.begin(), starts.end()) == starts.end());
}

TEST_CASE("a thin stage-1 leaf that the mesh reaches into starts at a reaching tetrahedron",
          "[kd_build]") {
  // Level 0: [0, 8) and a one-cell slab [8, 9) in x. One large hexahedron spans x 6.5..8.6:
  // all its centroids lie left of 8, yet it reaches into the slab.
  AmrHierarchy amr;
  amr.patches = {make_patch(0, {{0, 0, 0}, {7, 3, 3}}), make_patch(0, {{8, 0, 0}, {8, 3, 3}})};
  NearBodyBlock block;
  block.name = "reach";
  for (double z : {0.5, 3.5})
    for (double y : {0.5, 3.5})
      for (double x : {6.5, 8.6}) block.points.push_back({x, y, z});
  block.add_cell(CellType::hexahedron, {0, 1, 3, 2, 4, 5, 7, 6});
  const TetBlock body = tetrahedralize(block);
  std::vector<Vec3f> vertices;
  for (const Vec3d& p : body.points) vertices.push_back(Vec3f(p));
  const KdStage1 stage1 = build_kd_stage1(amr);
  REQUIRE(stage1.nodes.size() == 3);
  const KdStage2 stage2 = build_kd_stage2(stage1, make_span(vertices), make_span(body.tets), 16);
  const std::vector<KdNode> nodes = combine_kd_stages(stage1, stage2);
  REQUIRE(nodes[2].is_leaf());
  REQUIRE(nodes[2].patch_id() == 1);
  REQUIRE(nodes[2].child_or_tet >= 0);
  REQUIRE(nodes[1].is_leaf());
  REQUIRE(nodes[1].child_or_tet >= 0);
  // The reaching tetrahedron really extends past x = 8.
  float reach = 0.0f;
  for (int32_t v : body.tets[static_cast<size_t>(nodes[2].child_or_tet)].v)
    reach = std::max(reach, vertices[static_cast<size_t>(v)].x);
  REQUIRE(reach > 8.0f);
}
