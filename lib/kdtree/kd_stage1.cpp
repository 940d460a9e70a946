// Stage 1 of the hybrid KD-tree: the paper's Algorithm 1 (after Kähler and Abel). The tree is
// built in the integer index space of the finest level, where every patch face is exact, and
// converted to world-space float splits at the end.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>

#include "core/error.h"
#include "kdtree/kd_build.h"

namespace hv {

namespace {

// Half-open box [lo, hi) in finest-level cell indices.
struct FineBox {
  std::array<int64_t, 3> lo{0, 0, 0};
  std::array<int64_t, 3> hi{0, 0, 0};
  bool overlaps(const FineBox& o) const {
    for (int a = 0; a < 3; ++a)
      if (!(lo[a] < o.hi[a] && o.lo[a] < hi[a])) return false;
    return true;
  }
  bool contains(const FineBox& o) const {
    for (int a = 0; a < 3; ++a)
      if (o.lo[a] < lo[a] || o.hi[a] > hi[a]) return false;
    return true;
  }
};

struct BuildNode {
  FineBox box;
  uint32_t patch = KdNode::kNoPatch;
  int axis = -1;  // -1: leaf
  int64_t split = 0;
  int32_t left = -1;  // children in nodes_ (serialize() lays them out for the kernels)
  int32_t right = -1;
};

class Stage1Builder {
 public:
  explicit Stage1Builder(const AmrHierarchy& amr) : amr_(amr) {
    const int32_t levels = amr.level_count();
    finest_ratio_ = amr.ratio_to_level(std::max(levels - 1, 0));
    for (size_t p = 0; p < amr.patches.size(); ++p) {
      const AmrPatch& patch = amr.patches[p];
      if (patch.box.empty()) continue;
      const int64_t r = finest_ratio_ / amr.ratio_to_level(patch.level);
      FineBox box;
      for (int a = 0; a < 3; ++a) {
        box.lo[a] = int64_t(patch.box.lo[a]) * r;
        box.hi[a] = (int64_t(patch.box.hi[a]) + 1) * r;
      }
      fine_boxes_.push_back(box);
      patch_ids_.push_back(static_cast<uint32_t>(p));
      patch_levels_.push_back(patch.level);
    }
  }

  // Algorithm 1: the root is the bounding box of level 0; each level splits every leaf by
  // the planes that cut fewest of that level's patches.
  void build() {
    FineBox root;
    bool first = true;
    for (size_t i = 0; i < fine_boxes_.size(); ++i) {
      if (patch_levels_[i] != 0) continue;
      for (int a = 0; a < 3; ++a) {
        root.lo[a] = first ? fine_boxes_[i].lo[a] : std::min(root.lo[a], fine_boxes_[i].lo[a]);
        root.hi[a] = first ? fine_boxes_[i].hi[a] : std::max(root.hi[a], fine_boxes_[i].hi[a]);
      }
      first = false;
    }
    HV_CHECK_MSG(!first, "AMR hierarchy without a level-0 patch");
    nodes_.push_back({root, KdNode::kNoPatch, -1, 0, -1, -1});
    for (int32_t level = 0; level < amr_.level_count(); ++level) {
      std::vector<int32_t> leaves;
      for (size_t n = 0; n < nodes_.size(); ++n)
        if (nodes_[n].axis < 0) leaves.push_back(static_cast<int32_t>(n));
      for (int32_t leaf : leaves) {
        std::vector<size_t> list;
        for (size_t i = 0; i < fine_boxes_.size(); ++i)
          if (patch_levels_[i] == level &&
              fine_boxes_[i].overlaps(nodes_[static_cast<size_t>(leaf)].box))
            list.push_back(i);
        split_leaf(leaf, list);
      }
    }
  }

  // Children of one node follow each other, the root at 0 (kernels/step_view.h).
  std::vector<KdNode> serialize() const {
    std::vector<KdNode> out(1);
    emit(0, 0, out);
    return out;
  }

  Box3f world_box(const FineBox& box) const {
    Box3f b;
    for (int a = 0; a < 3; ++a) {
      b.lo[a] = world(a, box.lo[a]);
      b.hi[a] = world(a, box.hi[a]);
    }
    return b;
  }
  const FineBox& root_box() const { return nodes_[0].box; }

 private:
  float world(int axis, int64_t fine) const {
    const double h = amr_.spacing[axis] / finest_ratio_;
    return static_cast<float>(amr_.origin[axis] + static_cast<double>(fine) * h);
  }

  void split_leaf(int32_t node, const std::vector<size_t>& list) {
    if (list.empty()) return;
    const FineBox box = nodes_[static_cast<size_t>(node)].box;
    // One patch that holds the whole leaf: the leaf is resolved at this level. (The paper
    // stops at one patch; a patch that only partly covers the leaf must still be cut out, or
    // the leaf would mix two levels.)
    if (list.size() == 1 && fine_boxes_[list[0]].contains(box)) {
      nodes_[static_cast<size_t>(node)].patch = patch_ids_[list[0]];
      return;
    }
    // Candidate planes: the patches' faces strictly inside the leaf. They lie on this
    // level's cell boundaries, and so do the leaf's faces, so each side keeps a slab of cells.
    int best_axis = -1;
    int64_t best_plane = 0;
    size_t best_cuts = SIZE_MAX;
    double best_balance = 0.0;
    for (int axis = 0; axis < 3; ++axis) {
      const double extent = static_cast<double>(box.hi[axis] - box.lo[axis]);
      for (size_t i : list) {
        for (int64_t plane : {fine_boxes_[i].lo[axis], fine_boxes_[i].hi[axis]}) {
          if (plane <= box.lo[axis] || plane >= box.hi[axis]) continue;
          size_t cuts = 0;
          for (size_t j : list)
            if (fine_boxes_[j].lo[axis] < plane && plane < fine_boxes_[j].hi[axis]) ++cuts;
          // Ties go to the plane nearest the middle of the leaf (a shallower tree).
          const double balance = std::abs(static_cast<double>(plane - box.lo[axis]) / extent - 0.5);
          if (cuts < best_cuts || (cuts == best_cuts && balance < best_balance)) {
            best_cuts = cuts;
            best_balance = balance;
            best_axis = axis;
            best_plane = plane;
          }
        }
      }
    }
    HV_CHECK_MSG(best_axis >= 0, "KD stage 1: no split plane for a leaf with {} patches",
                 list.size());
    BuildNode left{box, nodes_[static_cast<size_t>(node)].patch, -1, 0, -1, -1};
    BuildNode right = left;
    left.box.hi[best_axis] = best_plane;
    right.box.lo[best_axis] = best_plane;
    const auto left_id = static_cast<int32_t>(nodes_.size());
    nodes_.push_back(left);
    nodes_.push_back(right);
    BuildNode& parent = nodes_[static_cast<size_t>(node)];
    parent.axis = best_axis;
    parent.split = best_plane;
    parent.left = left_id;
    parent.right = left_id + 1;

    for (int side = 0; side < 2; ++side) {
      const int32_t child = left_id + side;
      std::vector<size_t> sub;
      for (size_t i : list)
        if (fine_boxes_[i].overlaps(nodes_[static_cast<size_t>(child)].box)) sub.push_back(i);
      split_leaf(child, sub);
    }
  }

  void emit(int32_t node, size_t slot, std::vector<KdNode>& out) const {
    const BuildNode& n = nodes_[static_cast<size_t>(node)];
    if (n.axis < 0) {
      out[slot] = {0.0f, KdNode::pack(KdNode::kLeaf, n.patch), -1};
      return;
    }
    const size_t children = out.size();
    out.resize(children + 2);
    out[slot] = {world(n.axis, n.split), KdNode::pack(static_cast<uint32_t>(n.axis), n.patch),
                 static_cast<int32_t>(children)};
    emit(n.left, children, out);
    emit(n.right, children + 1, out);
  }

  const AmrHierarchy& amr_;
  int64_t finest_ratio_ = 1;
  std::vector<FineBox> fine_boxes_;
  std::vector<uint32_t> patch_ids_;
  std::vector<int32_t> patch_levels_;
  std::vector<BuildNode> nodes_;
};

}  // namespace

KdStage1 build_kd_stage1(const AmrHierarchy& amr) {
  HV_CHECK_MSG(amr.patches.size() < KdNode::kNoPatch, "{} AMR patches exceed the 30-bit patch id",
               amr.patches.size());
  Stage1Builder builder(amr);
  builder.build();
  KdStage1 stage1;
  stage1.nodes = builder.serialize();
  stage1.domain = builder.world_box(builder.root_box());
  return stage1;
}

KdStage1 build_kd_stage1(const AmrHierarchy& amr, const Box3f& near_body_bounds) {
  if (amr.empty()) {
    KdStage1 stage1;
    stage1.nodes = {{0.0f, KdNode::pack(KdNode::kLeaf, KdNode::kNoPatch), -1}};
    stage1.domain = near_body_bounds;
    return stage1;
  }
  KdStage1 inner = build_kd_stage1(amr);
  if (near_body_bounds.empty()) return inner;
  Box3f domain = inner.domain;
  domain.extend(near_body_bounds);

  // Wrap the AMR tree in splits that cut off each slab of the union lying outside it: one
  // child of each wrapper is an empty leaf (the outside slab), the other carries on inwards.
  // Laid out as: the wrappers and their leaves first, then the AMR tree, its root in the
  // last wrapper's inward slot and its other nodes after everything else.
  struct Cut {
    int axis;
    float plane;
    bool low;  // the outside slab is below the plane
  };
  std::vector<Cut> cuts;
  for (int a = 0; a < 3; ++a) {
    if (domain.lo[a] < inner.domain.lo[a]) cuts.push_back({a, inner.domain.lo[a], true});
    if (domain.hi[a] > inner.domain.hi[a]) cuts.push_back({a, inner.domain.hi[a], false});
  }
  if (cuts.empty()) return inner;
  const KdNode empty_leaf{0.0f, KdNode::pack(KdNode::kLeaf, KdNode::kNoPatch), -1};
  std::vector<KdNode> nodes(1);
  size_t slot = 0;  // where the next wrapper (or finally the AMR root) goes
  for (const Cut& cut : cuts) {
    const size_t children = nodes.size();
    nodes.resize(children + 2);
    nodes[slot] = {cut.plane, KdNode::pack(static_cast<uint32_t>(cut.axis), KdNode::kNoPatch),
                   static_cast<int32_t>(children)};
    nodes[cut.low ? children : children + 1] = empty_leaf;
    slot = cut.low ? children + 1 : children;
  }
  // The AMR root takes `slot`; its other nodes follow, shifted.
  const size_t base = nodes.size();
  auto place = [&](int32_t index) {
    return index == 0 ? static_cast<int32_t>(slot) : static_cast<int32_t>(base) + index - 1;
  };
  nodes.resize(base + inner.nodes.size() - 1);
  for (size_t i = 0; i < inner.nodes.size(); ++i) {
    KdNode node = inner.nodes[i];
    if (!node.is_leaf()) node.child_or_tet = place(node.child_or_tet);
    nodes[static_cast<size_t>(place(static_cast<int32_t>(i)))] = node;
  }
  KdStage1 stage1;
  stage1.nodes = std::move(nodes);
  stage1.domain = domain;
  return stage1;
}

}  // namespace hv
