// Front-to-back traversal of the hybrid KD-tree with an explicit stack (paper 6.2.1, after
// Wald's standard algorithm): yields the leaves a ray crosses, in ray order, each with its ray
// interval. The stack is kept in the traversal state so that the single-pass method can repair
// it after the ray leaves the near-body grid (Algorithm 2, lines 29-34).
#pragma once

#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/step_view.h"

namespace hv {

constexpr int kKdStackSize = 64;

struct KdStackEntry {
  int32_t node;
  float t_near, t_far;
};

struct KdTraversal {
  KdStackEntry stack[kKdStackSize];
  int32_t size = 0;
  int32_t overflowed = 0;  // a far child was dropped (a tree deeper than the stack)

  HV_HOST_DEVICE void push(int32_t node, float t_near, float t_far) {
    if (size < kKdStackSize) {
      stack[size++] = KdStackEntry{node, t_near, t_far};
    } else {
      overflowed = 1;
    }
  }
};

// Starts a traversal of [t_near, t_far] (already clipped to the root box).
HV_HOST_DEVICE inline void kd_begin(KdTraversal& trav, float t_near, float t_far) {
  trav.size = 0;
  trav.push(0, t_near, t_far);
}

// The next leaf along the ray and its interval; false when the tree is done.
HV_HOST_DEVICE inline bool kd_next_leaf(Span<const KdNode> nodes, const Ray& ray, KdTraversal& trav,
                                        int32_t& leaf, float& t_near, float& t_far) {
  while (trav.size > 0) {
    const KdStackEntry e = trav.stack[--trav.size];
    int32_t node = e.node;
    float tn = e.t_near, t_end = e.t_far;
    if (!(tn < t_end)) continue;
    for (uint64_t depth = 0; depth <= nodes.size(); ++depth) {
      const KdNode n = nodes[node];
      if (n.is_leaf()) {
        leaf = node;
        t_near = tn;
        t_far = t_end;
        return true;
      }
      const int axis = static_cast<int>(n.axis());
      const float o = ray.origin[axis], d = ray.dir[axis];
      const int32_t left = n.child_or_tet, right = n.child_or_tet + 1;
      const bool left_first = o < n.split || (o == n.split && d <= 0.0f);
      const int32_t near_child = left_first ? left : right;
      const int32_t far_child = left_first ? right : left;
      if (d == 0.0f) {
        node = near_child;
        continue;
      }
      const float t_split = (n.split - o) / d;
      if (t_split >= t_end || t_split <= 0.0f) {
        node = near_child;
      } else if (t_split <= tn) {
        node = far_child;
      } else {
        trav.push(far_child, t_split, t_end);
        node = near_child;
        t_end = t_split;
      }
    }
    return false;  // a malformed tree (a cycle): stop rather than loop
  }
  return false;
}

// Algorithm 2's stack repair: the ray continues at t_resume (where it left the near-body
// grid). The rest of the current leaf [t_resume, leaf_far] is pushed back first; then entries
// wholly before t_resume are dropped and the top one starts at t_resume.
HV_HOST_DEVICE inline void kd_resume_at(KdTraversal& trav, int32_t leaf, float leaf_far,
                                        float t_resume) {
  if (t_resume < leaf_far) trav.push(leaf, t_resume, leaf_far);
  while (trav.size > 0 && trav.stack[trav.size - 1].t_far <= t_resume) --trav.size;
  if (trav.size > 0 && trav.stack[trav.size - 1].t_near < t_resume) {
    trav.stack[trav.size - 1].t_near = t_resume;
  }
}

}  // namespace hv
