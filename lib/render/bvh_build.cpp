#include "render/bvh_build.h"

#include <algorithm>
#include <cstdlib>
#include <numeric>

#include "core/error.h"
#include "core/parallel.h"
#include "kernels/block_select.h"

namespace hv {

namespace {

struct Builder {
  const std::vector<Box3f>& boxes;
  const std::vector<int32_t>* groups;  // item i's group, non-decreasing in i; or null
  std::vector<Vec3f> centers;
  Bvh bvh;

  void build(int32_t node_index, int32_t begin, int32_t end) {
    Box3f bounds, centroid_bounds;
    for (int32_t i = begin; i < end; ++i) {
      bounds.extend(boxes[bvh.items[i]]);
      centroid_bounds.extend(centers[bvh.items[i]]);
    }
    bvh.nodes[node_index].bounds = bounds;
    if (groups != nullptr) {
      // Groups first: a range of several groups (still in item order, so sorted by group) is
      // cut at the group boundary nearest its middle; a one-group inner node is marked.
      const int32_t first_group = (*groups)[bvh.items[begin]];
      if ((*groups)[bvh.items[end - 1]] != first_group) {
        const int32_t want = begin + (end - begin) / 2;
        int32_t cut = -1;
        for (int32_t i = begin + 1; i < end; ++i) {
          if ((*groups)[bvh.items[i]] == (*groups)[bvh.items[i - 1]]) continue;
          if (cut < 0 || std::abs(i - want) < std::abs(cut - want)) cut = i;
        }
        const int32_t left = static_cast<int32_t>(bvh.nodes.size());
        bvh.nodes.emplace_back();
        bvh.nodes.emplace_back();
        bvh.nodes[node_index].first = left;
        bvh.nodes[node_index].count = 0;
        build(left, begin, cut);
        build(left + 1, cut, end);
        return;
      }
    }
    const Vec3f extent = centroid_bounds.size();
    if (end - begin <= kBvhLeafSize || (extent.x <= 0 && extent.y <= 0 && extent.z <= 0)) {
      bvh.nodes[node_index].first = begin;
      bvh.nodes[node_index].count = end - begin;
      return;
    }
    const int axis =
        extent.x >= extent.y && extent.x >= extent.z ? 0 : (extent.y >= extent.z ? 1 : 2);
    const int32_t mid = begin + (end - begin) / 2;
    std::nth_element(bvh.items.begin() + begin, bvh.items.begin() + mid, bvh.items.begin() + end,
                     [&](int32_t a, int32_t b) { return centers[a][axis] < centers[b][axis]; });
    const int32_t left = static_cast<int32_t>(bvh.nodes.size());
    bvh.nodes.emplace_back();
    bvh.nodes.emplace_back();
    bvh.nodes[node_index].first = left;
    bvh.nodes[node_index].count = groups != nullptr ? -1 - (*groups)[bvh.items[begin]] : 0;
    build(left, begin, mid);
    build(left + 1, mid, end);
  }
};

Box3f padded(Box3f box, float relative) {
  const Vec3f size = box.size();
  const float pad = relative * max_of(size.x, max_of(size.y, size.z)) + 1e-30f;
  box.lo -= Vec3f{pad, pad, pad};
  box.hi += Vec3f{pad, pad, pad};
  return box;
}

}  // namespace

Bvh build_bvh(const std::vector<Box3f>& boxes, const std::vector<int32_t>* groups) {
  HV_CHECK(boxes.size() < (uint64_t(1) << 31));
  HV_CHECK(groups == nullptr || groups->size() == boxes.size());
  Builder builder{boxes, groups, {}, {}};
  if (boxes.empty()) return {};
  builder.centers.reserve(boxes.size());
  for (const Box3f& b : boxes) builder.centers.push_back(b.center());
  builder.bvh.items.resize(boxes.size());
  std::iota(builder.bvh.items.begin(), builder.bvh.items.end(), 0);
  builder.bvh.nodes.reserve(2 * boxes.size() / kBvhLeafSize + 2);
  builder.bvh.nodes.emplace_back();
  builder.build(0, 0, static_cast<int32_t>(boxes.size()));
  return std::move(builder.bvh);
}

Bvh build_boundary_bvh(const StepView& step) {
  std::vector<Box3f> boxes(step.boundary.size());
  for (uint64_t i = 0; i < step.boundary.size(); ++i) {
    Box3f box;
    for (int k = 0; k < 3; ++k) box.extend(step.vertices[step.boundary[i].v[k]]);
    boxes[i] = padded(box, 1e-5f);
  }
  return build_bvh(boxes);
}

Bvh build_tet_bvh(const StepView& step) {
  std::vector<Box3f> boxes(step.tets.size());
  for (uint64_t i = 0; i < step.tets.size(); ++i) {
    Box3f box;
    for (int k = 0; k < 4; ++k) box.extend(step.vertices[step.tets[i].v[k]]);
    boxes[i] = padded(box, 1e-4f);
  }
  if (step.block_count <= 1 || step.tet_block.size() != step.tets.size()) return build_bvh(boxes);
  // Blocks' tetrahedra follow each other (store_types.cpp), so tet_block is non-decreasing.
  std::vector<int32_t> blocks(step.tet_block.begin(), step.tet_block.end());
  HV_CHECK(std::is_sorted(blocks.begin(), blocks.end()));
  return build_bvh(boxes, &blocks);
}

std::vector<uint8_t> contested_tets(const StepView& step, const Bvh& tet_bvh) {
  const size_t n = step.tets.size();
  if (step.block_count <= 1 || step.tet_block.size() != n || tet_bvh.nodes.empty()) return {};
  std::vector<uint8_t> contested(n, 0);
  parallel_for(
      0, int64_t(n),
      [&](int64_t i) {
        const int32_t tet = int32_t(i), block = step.tet_block[tet];
        const float rank = tet_size_rank(step, tet);
        Box3f box;
        for (int k = 0; k < 4; ++k) box.extend(step.vertices[step.tets[tet].v[k]]);
        box = padded(box, 1e-4f);
        std::vector<int32_t> stack{0};
        while (!stack.empty() && !contested[tet]) {
          const BvhNode& node = tet_bvh.nodes[stack.back()];
          stack.pop_back();
          if (!node.bounds.overlaps(box)) continue;
          if (node.count <= 0) {
            if (node.count < 0 && -node.count - 1 == block) continue;  // its own block
            stack.push_back(node.first);
            stack.push_back(node.first + 1);
            continue;
          }
          for (int32_t k = 0; k < node.count; ++k) {
            const int32_t other = tet_bvh.items[node.first + k];
            const int32_t other_block = step.tet_block[other];
            if (other_block != block &&
                tet_beats(tet_size_rank(step, other), other_block, rank, block)) {
              contested[tet] = 1;
              break;
            }
          }
        }
      },
      256);
  return contested;
}

}  // namespace hv
