#include "store/store_validate.h"

#include <cmath>

#include "core/error.h"

namespace hv {

std::vector<std::string> check_step(const StepView& step, const std::string& where, size_t limit) {
  std::vector<std::string> problems;
  auto report = [&](std::string message) {
    if (problems.size() < limit) problems.push_back(where + ": " + std::move(message));
  };
  const auto vertex_count = static_cast<int64_t>(step.vertices.size());
  const auto tet_count = static_cast<int64_t>(step.tets.size());
  if (step.neighbors.size() != step.tets.size() || step.tet_block.size() != step.tets.size()) {
    report(fmt::format("{} tets but {} neighbour entries and {} block ids", tet_count,
                       step.neighbors.size(), step.tet_block.size()));
    return problems;
  }
  if (step.vertex_values.size() != step.vertices.size()) {
    report(fmt::format("{} values for {} vertices", step.vertex_values.size(), vertex_count));
  }
  if (!step.vertex_gradients.empty() && step.vertex_gradients.size() != step.vertices.size()) {
    report(fmt::format("{} gradients for {} vertices", step.vertex_gradients.size(), vertex_count));
  }
  for (int64_t t = 0; t < tet_count; ++t) {
    const int32_t block = step.tet_block[t];
    if (block < 0 || block >= step.block_count) {
      report(fmt::format("tet {} in block {} of {}", t, block, step.block_count));
      continue;
    }
    for (int k = 0; k < 4; ++k) {
      const int32_t v = step.tets[t].v[k];
      if (v < 0 || v >= vertex_count) report(fmt::format("tet {} vertex {} = {}", t, k, v));
      const int32_t n = step.neighbors[t].n[k];
      if (n < -1 || n >= tet_count) {
        report(fmt::format("tet {} neighbour {} = {} outside -1..{}", t, k, n, tet_count - 1));
      } else if (n >= 0 && step.tet_block[n] != block) {
        report(fmt::format("tet {} (block {}) has neighbour {} in block {}", t, block, n,
                           step.tet_block[n]));
      }
    }
  }
  for (size_t i = 0; i < step.boundary.size(); ++i) {
    const BoundaryTriangle& b = step.boundary[i];
    if (b.tet < 0 || b.tet >= tet_count) report(fmt::format("boundary {} tet {}", i, b.tet));
    for (int k = 0; k < 3; ++k) {
      if (b.v[k] < 0 || b.v[k] >= vertex_count)
        report(fmt::format("boundary {} vertex {}", i, b.v[k]));
    }
  }
  for (size_t i = 0; i < step.patches.size(); ++i) {
    const AmrPatchView& p = step.patches[i];
    const bool dims_ok = p.dims[0] > 0 && p.dims[1] > 0 && p.dims[2] > 0;
    const uint64_t samples =
        dims_ok ? uint64_t(p.dims[0]) * uint64_t(p.dims[1]) * uint64_t(p.dims[2]) : 0;
    if (!dims_ok || p.sample_offset > step.amr_values.size() ||
        samples > step.amr_values.size() - p.sample_offset) {
      report(fmt::format("patch {} does not fit the {} AMR samples", i, step.amr_values.size()));
    }
  }
  // KD-tree: children lie after their parent (so every walk ends), leaves name a patch of the
  // table (or none) and a tet of the step (or -1).
  const auto node_count = static_cast<int64_t>(step.kd_nodes.size());
  for (int64_t i = 0; i < node_count; ++i) {
    const KdNode& node = step.kd_nodes[i];
    if (node.is_leaf()) {
      const uint32_t patch = node.patch_id();
      if (patch != KdNode::kNoPatch && patch >= step.patches.size()) {
        report(fmt::format("KD leaf {} names patch {} of {}", i, patch, step.patches.size()));
      }
      if (node.child_or_tet < -1 || node.child_or_tet >= tet_count) {
        report(fmt::format("KD leaf {} starts at tet {} of {}", i, node.child_or_tet, tet_count));
      }
    } else {
      if (!std::isfinite(node.split)) report(fmt::format("KD node {} split is not finite", i));
      if (node.child_or_tet <= i || node.child_or_tet + 1 >= node_count) {
        report(fmt::format("KD node {} children at {} (of {} nodes)", i, node.child_or_tet,
                           node_count));
      }
    }
  }
  return problems;
}

void require_sound_step(const StepView& step, const std::string& where) {
  const std::vector<std::string> problems = check_step(step, where, 1);
  if (!problems.empty()) throw Error(ExitCode::corrupt_store, problems.front());
}

}  // namespace hv
