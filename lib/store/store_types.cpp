#include "store/store_types.h"

#include <cmath>

#include "core/error.h"

namespace hv {

const char* position_mode_name(PositionMode mode) {
  switch (mode) {
    case PositionMode::same:
      return "same";
    case PositionMode::rigid:
      return "rigid";
    case PositionMode::explicit_positions:
      return "explicit";
  }
  return "?";
}

HostStep assemble_host_step(const StepProduct& product, size_t variable,
                            const std::string& field_name, bool gradients, bool kd_stage2) {
  HV_CHECK(variable < product.variables.size());
  const StepVariable& var = product.variables[variable];
  HostStep step;
  step.step_index = product.step;
  step.time = product.time;
  step.field = field_name;
  uint64_t vertex_total = 0, tet_total = 0, boundary_total = 0;
  for (const StepBlock& block : product.blocks) {
    vertex_total += block.positions.size();
    tet_total += block.tets.size();
    boundary_total += block.boundary.size();
  }
  step.vertices.reserve(vertex_total);
  step.tets.reserve(tet_total);
  step.neighbors.reserve(tet_total);
  step.tet_block.reserve(tet_total);
  step.boundary.reserve(boundary_total);
  int32_t vertex_base = 0, tet_base = 0;
  for (size_t b = 0; b < product.blocks.size(); ++b) {
    const StepBlock& block = product.blocks[b];
    step.vertices.insert(step.vertices.end(), block.positions.begin(), block.positions.end());
    for (const Tet& t : block.tets) {
      step.tets.push_back({{t.v[0] + vertex_base, t.v[1] + vertex_base, t.v[2] + vertex_base,
                            t.v[3] + vertex_base}});
    }
    for (const TetNeighbors& n : block.neighbors) {
      TetNeighbors global = n;
      for (int32_t& id : global.n) id = id < 0 ? -1 : id + tet_base;
      step.neighbors.push_back(global);
    }
    step.tet_block.insert(step.tet_block.end(), block.tets.size(), static_cast<int32_t>(b));
    for (const BoundaryTriangle& tri : block.boundary) {
      step.boundary.push_back(
          {{tri.v[0] + vertex_base, tri.v[1] + vertex_base, tri.v[2] + vertex_base},
           tri.tet + tet_base});
    }
    vertex_base += static_cast<int32_t>(block.positions.size());
    tet_base += static_cast<int32_t>(block.tets.size());
  }
  step.vertex_values = var.vertex_values;
  if (gradients) step.vertex_gradients = var.vertex_gradients;
  step.patches = var.patches;
  step.amr_values = var.amr_values;
  step.kd_nodes =
      kd_stage2 ? combine_kd_stages(product.kd_stage1, product.kd_stage2) : product.kd_stage1.nodes;
  step.domain = product.domain;
  step.value_min = var.value_min;
  step.value_max = var.value_max;
  step.block_count = static_cast<int32_t>(product.blocks.size());
  return step;
}

void compute_value_range(StepVariable& variable) {
  bool any = false;
  float lo = 0.0f, hi = 0.0f;
  auto visit = [&](const std::vector<float>& values) {
    for (float v : values) {
      if (!std::isfinite(v)) continue;
      if (!any) {
        lo = hi = v;
        any = true;
      } else {
        lo = v < lo ? v : lo;
        hi = v > hi ? v : hi;
      }
    }
  };
  visit(variable.vertex_values);
  visit(variable.amr_values);
  variable.value_min = lo;
  variable.value_max = hi;
}

Box3f step_domain(const StepProduct& product) {
  Box3f domain = product.kd_stage1.domain;
  for (const StepBlock& block : product.blocks) {
    for (const Vec3f& p : block.positions) domain.extend(p);
  }
  return domain;
}

}  // namespace hv
