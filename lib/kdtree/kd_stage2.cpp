// Stage 2 of the hybrid KD-tree: the stage-1 leaves that hold near-body cells are subdivided
// by the cells' centroids (median splits on the widest axis) until fewer than `leaf_cells`
// remain; each leaf starts cell location at the cell whose centroid is nearest its centre.
#include <algorithm>
#include <atomic>
#include <cmath>

#include <tbb/parallel_invoke.h>

#include "core/error.h"
#include "core/parallel.h"
#include "kdtree/kd_build.h"

namespace hv {

namespace {

constexpr int kMaxDepth = 48;                   // per stage-2 subtree; float splits run out first
constexpr int64_t kParallelCentroids = 100000;  // subtrees at least this big build in parallel
constexpr int64_t kSampledMedian = 1024;        // above this count the split is a sampled median
constexpr int kMaxMedianSample = 511;

// A tetrahedron's centroid with its id: the build permutes these in place, so the median
// searches read memory in order instead of chasing ids into a centroid table.
struct Item {
  Vec3f centroid;
  int32_t tet;
};
static_assert(sizeof(Item) == 16);

struct Stage2Builder {
  int leaf_cells;

  // A subtree over tets [first, last), root at index 0, children by local index.
  std::vector<KdNode> build(const Box3f& box, Item* first, Item* last, uint32_t patch,
                            int depth) const {
    std::vector<KdNode> out(1);
    build_into(out, 0, box, first, last, patch, depth);
    return out;
  }

  void build_into(std::vector<KdNode>& out, size_t slot, const Box3f& box, Item* first, Item* last,
                  uint32_t patch, int depth) const {
    const int64_t count = last - first;
    int axis = -1;
    float split = 0.0f;
    Item* middle = nullptr;
    if (count >= leaf_cells && depth < kMaxDepth)
      choose_split(box, first, last, axis, split, middle);
    if (axis < 0) {
      out[slot] = {0.0f, KdNode::pack(KdNode::kLeaf, patch), start_tet(box, first, last)};
      return;
    }
    Box3f left_box = box, right_box = box;
    left_box.hi[axis] = split;
    right_box.lo[axis] = split;
    if (count >= kParallelCentroids) {
      std::vector<KdNode> left, right;
      tbb::parallel_invoke([&] { left = build(left_box, first, middle, patch, depth + 1); },
                           [&] { right = build(right_box, middle, last, patch, depth + 1); });
      // [this, left root, right root, left rest, right rest], indices remapped.
      const size_t children = out.size();
      out.resize(children + left.size() + right.size());
      auto append = [&](const std::vector<KdNode>& sub, size_t root_slot, size_t rest) {
        auto place = [&](int32_t i) {
          return i == 0 ? root_slot : rest + static_cast<size_t>(i) - 1;
        };
        for (size_t i = 0; i < sub.size(); ++i) {
          KdNode node = sub[i];
          if (!node.is_leaf()) node.child_or_tet = static_cast<int32_t>(place(node.child_or_tet));
          out[place(static_cast<int32_t>(i))] = node;
        }
      };
      append(left, children, children + 2);
      append(right, children + 1, children + 2 + left.size() - 1);
      out[slot] = {split, KdNode::pack(static_cast<uint32_t>(axis), patch),
                   static_cast<int32_t>(children)};
      return;
    }
    const size_t children = out.size();
    out.resize(children + 2);
    out[slot] = {split, KdNode::pack(static_cast<uint32_t>(axis), patch),
                 static_cast<int32_t>(children)};
    build_into(out, children, left_box, first, middle, patch, depth + 1);
    build_into(out, children + 1, right_box, middle, last, patch, depth + 1);
  }

  // A median split of the centroids, on the node box's widest axis first (no pass over the
  // centroids to choose it); when that axis cannot separate them (a flat or clustered set),
  // on the axis where they spread most. Both sides non-empty, or no split (axis stays -1).
  void choose_split(const Box3f& box, Item* first, Item* last, int& axis, float& split,
                    Item*& middle) const {
    const Vec3f extent = box.size();
    int widest = 0;
    for (int a = 1; a < 3; ++a)
      if (extent[a] > extent[widest]) widest = a;
    if (split_on(box, widest, median(first, last, widest), first, last, axis, split, middle))
      return;
    Box3f spread;
    for (Item* t = first; t != last; ++t) spread.extend(t->centroid);
    const Vec3f size = spread.size();
    widest = 0;
    for (int a = 1; a < 3; ++a)
      if (size[a] > size[widest]) widest = a;
    if (!(size[widest] > 0.0f)) return;  // all centroids coincide
    if (split_on(box, widest, median(first, last, widest), first, last, axis, split, middle))
      return;
    // Many centroids equal the median: split halfway through their spread instead.
    float plane = 0.5f * (spread.lo[widest] + spread.hi[widest]);
    if (!(plane > spread.lo[widest])) plane = spread.hi[widest];
    split_on(box, widest, plane, first, last, axis, split, middle);
  }

  static float median(Item* first, Item* last, int a) {
    auto coord = [a](const Item& t) { return t.centroid[a]; };
    const int64_t count = last - first;
    if (count > kSampledMedian) {
      // The median of an even sample: near enough to balance, and a pass cheaper than an
      // exact selection over millions of centroids.
      const int samples = count > 64 * kMaxMedianSample ? kMaxMedianSample : 127;
      float sample[kMaxMedianSample];
      for (int i = 0; i < samples; ++i)
        sample[i] = coord(first[(count * (2 * i + 1)) / (2 * samples)]);
      std::nth_element(sample, sample + samples / 2, sample + samples);
      return sample[samples / 2];
    }
    // The exact median of the coordinates alone (4 bytes each, not 16): split_on then moves
    // the items once.
    float values[kSampledMedian];
    for (int64_t i = 0; i < count; ++i) values[i] = coord(first[i]);
    std::nth_element(values, values + count / 2, values + count);
    return values[count / 2];
  }

  // Partitions at `plane` (below goes left, as the traversal does); true when both sides
  // hold centroids and the plane lies inside the node.
  static bool split_on(const Box3f& box, int a, float plane, Item* first, Item* last, int& axis,
                       float& split, Item*& middle) {
    if (!(plane > box.lo[a] && plane < box.hi[a])) return false;
    Item* cut = std::partition(first, last, [&](const Item& t) { return t.centroid[a] < plane; });
    if (cut == first || cut == last) return false;
    axis = a;
    split = plane;
    middle = cut;
    return true;
  }

  int32_t start_tet(const Box3f& box, const Item* first, const Item* last) const {
    const Vec3f centre = box.center();
    int32_t best = -1;
    float best_d2 = 0.0f;
    for (const Item* t = first; t != last; ++t) {
      const Vec3f d = t->centroid - centre;
      const float d2 = dot(d, d);
      if (best < 0 || d2 < best_d2) {
        best = t->tet;
        best_d2 = d2;
      }
    }
    return best;
  }
};

// Descends the stage-1 tree to the leaf holding `p` (below the split goes left).
uint32_t find_leaf(const std::vector<KdNode>& nodes, const Vec3f& p) {
  uint32_t node = 0;
  while (!nodes[node].is_leaf()) {
    const KdNode& n = nodes[node];
    node =
        static_cast<uint32_t>(n.child_or_tet) + (p[static_cast<int>(n.axis())] < n.split ? 0 : 1);
  }
  return node;
}

void leaf_boxes(const std::vector<KdNode>& nodes, uint32_t node, const Box3f& box,
                std::vector<Box3f>& out) {
  out[node] = box;
  const KdNode& n = nodes[node];
  if (n.is_leaf()) return;
  const int axis = static_cast<int>(n.axis());
  Box3f left = box, right = box;
  left.hi[axis] = n.split;
  right.lo[axis] = n.split;
  leaf_boxes(nodes, static_cast<uint32_t>(n.child_or_tet), left, out);
  leaf_boxes(nodes, static_cast<uint32_t>(n.child_or_tet) + 1, right, out);
}

bool boxes_overlap(const Box3f& a, const Box3f& b) {
  for (int axis = 0; axis < 3; ++axis)
    if (!(a.lo[axis] < b.hi[axis] && b.lo[axis] < a.hi[axis])) return false;
  return true;
}

// For each stage-1 leaf that no centroid falls in but some tetrahedron's bounding box reaches
// into, the reaching tetrahedron whose centroid is nearest the leaf's centre (else -1), so
// that cell location still starts inside the mesh in thin leaves at its edge. Only the
// tetrahedra whose box leaves their own leaf are examined.
std::vector<int32_t> reaching_tets(const KdStage1& stage1, const std::vector<Box3f>& boxes,
                                   const std::vector<int64_t>& start, Span<const Vec3f> vertices,
                                   Span<const Tet> tets, const std::vector<Vec3f>& centroids,
                                   const std::vector<uint32_t>& leaf_of) {
  const size_t node_count = stage1.nodes.size();
  std::vector<int32_t> best(node_count, -1);
  std::vector<float> best_d2(node_count, 0.0f);
  auto tet_box = [&](size_t t) {
    Box3f box;
    for (int32_t v : tets[t].v) box.extend(vertices[static_cast<uint64_t>(v)]);
    return box;
  };
  std::vector<uint8_t> crossing(tets.size(), 0);
  parallel_for(
      0, static_cast<int64_t>(tets.size()),
      [&](int64_t t) {
        const Box3f box = tet_box(static_cast<size_t>(t));
        const Box3f& leaf = boxes[leaf_of[static_cast<size_t>(t)]];
        for (int a = 0; a < 3; ++a)
          if (box.lo[a] < leaf.lo[a] || box.hi[a] > leaf.hi[a])
            crossing[static_cast<size_t>(t)] = 1;
      },
      4096);
  std::vector<uint32_t> stack;
  for (size_t t = 0; t < tets.size(); ++t) {
    if (!crossing[t]) continue;
    const Box3f box = tet_box(t);
    stack.assign(1, 0);
    while (!stack.empty()) {
      const uint32_t n = stack.back();
      stack.pop_back();
      if (!boxes_overlap(box, boxes[n])) continue;
      const KdNode& node = stage1.nodes[n];
      if (!node.is_leaf()) {
        stack.push_back(static_cast<uint32_t>(node.child_or_tet));
        stack.push_back(static_cast<uint32_t>(node.child_or_tet) + 1);
        continue;
      }
      if (start[n + 1] > start[n]) continue;  // holds centroids: stage 2 proper
      const Vec3f d = centroids[t] - boxes[n].center();
      const float d2 = dot(d, d);
      if (best[n] < 0 || d2 < best_d2[n]) {
        best[n] = static_cast<int32_t>(t);
        best_d2[n] = d2;
      }
    }
  }
  return best;
}

}  // namespace

KdStage2 build_kd_stage2(const KdStage1& stage1, Span<const Vec3f> vertices, Span<const Tet> tets,
                         int leaf_cells) {
  if (leaf_cells < 2)
    fail(ExitCode::usage, "KD-tree leaf size {} is too small: at least 2 cells per leaf",
         leaf_cells);
  HV_CHECK(!stage1.nodes.empty());
  HV_CHECK_MSG(tets.size() < static_cast<uint64_t>(INT32_MAX), "{} tetrahedra exceed 32-bit ids",
               tets.size());
  KdStage2 stage2;
  if (tets.empty()) return stage2;

  const auto tet_count = static_cast<int64_t>(tets.size());
  std::vector<Vec3f> centroids(tets.size());
  std::vector<uint32_t> leaf_of(tets.size());
  std::atomic<bool> bad_vertex{false};
  parallel_for(
      0, tet_count,
      [&](int64_t t) {
        const Tet& tet = tets[static_cast<uint64_t>(t)];
        Vec3f sum;
        for (int32_t v : tet.v) {
          if (v < 0 || static_cast<uint64_t>(v) >= vertices.size()) {
            bad_vertex.store(true);
            return;
          }
          sum += vertices[static_cast<uint64_t>(v)];
        }
        centroids[static_cast<size_t>(t)] = sum * 0.25f;
        leaf_of[static_cast<size_t>(t)] =
            find_leaf(stage1.nodes, centroids[static_cast<size_t>(t)]);
      },
      4096);
  HV_CHECK_MSG(!bad_vertex.load(), "KD stage 2: a tetrahedron names a vertex outside the {} given",
               vertices.size());

  // Tetrahedra grouped by stage-1 leaf (counting sort, ascending tet ids within a leaf).
  const size_t node_count = stage1.nodes.size();
  std::vector<int64_t> start(node_count + 1, 0);
  for (uint32_t leaf : leaf_of) ++start[leaf + 1];
  for (size_t n = 0; n < node_count; ++n) start[n + 1] += start[n];
  std::vector<Box3f> boxes(node_count);
  leaf_boxes(stage1.nodes, 0, stage1.domain, boxes);
  const std::vector<int32_t> reach_start =
      reaching_tets(stage1, boxes, start, vertices, tets, centroids, leaf_of);
  std::vector<Item> order(tets.size());
  {
    std::vector<int64_t> fill(start.begin(), start.end() - 1);
    for (size_t t = 0; t < tets.size(); ++t)
      order[static_cast<size_t>(fill[leaf_of[t]]++)] = {centroids[t], static_cast<int32_t>(t)};
  }
  centroids.clear();
  centroids.shrink_to_fit();

  for (uint32_t n = 0; n < node_count; ++n)
    if (stage1.nodes[n].is_leaf() && (start[n + 1] > start[n] || reach_start[n] >= 0))
      stage2.grafted_leaves.push_back(n);
  const Stage2Builder builder{leaf_cells};
  std::vector<std::vector<KdNode>> subtrees(stage2.grafted_leaves.size());
  parallel_for(0, static_cast<int64_t>(subtrees.size()), [&](int64_t g) {
    const uint32_t leaf = stage2.grafted_leaves[static_cast<size_t>(g)];
    const uint32_t patch = stage1.nodes[leaf].patch_id();
    if (start[leaf + 1] == start[leaf]) {
      subtrees[static_cast<size_t>(g)] = {
          {0.0f, KdNode::pack(KdNode::kLeaf, patch), reach_start[leaf]}};
      return;
    }
    subtrees[static_cast<size_t>(g)] = builder.build(boxes[leaf], order.data() + start[leaf],
                                                     order.data() + start[leaf + 1], patch, 0);
  });

  // Each subtree's root replaces its leaf; the rest go after stage 1, child offsets absolute.
  uint64_t cursor = node_count;
  for (size_t g = 0; g < subtrees.size(); ++g) {
    const std::vector<KdNode>& sub = subtrees[g];
    auto place = [&](int32_t i) {
      return static_cast<int32_t>(cursor + static_cast<uint64_t>(i) - 1);
    };
    HV_CHECK_MSG(cursor + sub.size() < static_cast<uint64_t>(INT32_MAX), "KD-tree too large");
    for (size_t i = 0; i < sub.size(); ++i) {
      KdNode node = sub[i];
      if (!node.is_leaf()) node.child_or_tet = place(node.child_or_tet);
      if (i == 0)
        stage2.grafted_roots.push_back(node);
      else
        stage2.nodes.push_back(node);
    }
    cursor += sub.size() - 1;
  }
  return stage2;
}

std::vector<KdNode> combine_kd_stages(const KdStage1& stage1, const KdStage2& stage2) {
  HV_CHECK(stage2.grafted_leaves.size() == stage2.grafted_roots.size());
  std::vector<KdNode> nodes = stage1.nodes;
  for (size_t g = 0; g < stage2.grafted_leaves.size(); ++g) {
    const uint32_t leaf = stage2.grafted_leaves[g];
    HV_CHECK_MSG(leaf < nodes.size() && nodes[leaf].is_leaf(),
                 "KD stage 2 grafts onto node {}, which is not a stage-1 leaf", leaf);
    nodes[leaf] = stage2.grafted_roots[g];
  }
  nodes.insert(nodes.end(), stage2.nodes.begin(), stage2.nodes.end());
  return nodes;
}

}  // namespace hv
