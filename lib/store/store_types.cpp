#include "store/store_types.h"

#include <algorithm>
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
                            const std::string& field_name, bool gradients, bool kd_stage2,
                            bool page_locked) {
  HV_CHECK(variable < product.variables.size());
  const StepVariable& var = product.variables[variable];
  std::vector<KdNode> combined;
  if (kd_stage2) combined = combine_kd_stages(product.kd_stage1, product.kd_stage2);
  const std::vector<KdNode>& kd_nodes = kd_stage2 ? combined : product.kd_stage1.nodes;

  // The counts first, so that every array is written once, in place, into the step's buffer.
  StepView shape;  // spans with sizes only (no data), to plan the layout
  uint64_t vertex_total = 0, tet_total = 0, boundary_total = 0;
  for (const StepBlock& block : product.blocks) {
    vertex_total += block.positions.size();
    tet_total += block.tets.size();
    boundary_total += block.boundary.size();
  }
  shape.vertices = {nullptr, vertex_total};
  shape.tets = {nullptr, tet_total};
  shape.neighbors = {nullptr, tet_total};
  shape.tet_block = {nullptr, tet_total};
  shape.vertex_values = make_span(var.vertex_values);
  if (gradients) shape.vertex_gradients = make_span(var.vertex_gradients);
  shape.boundary = {nullptr, boundary_total};
  shape.patches = make_span(var.patches);
  shape.amr_values = make_span(var.amr_values);
  shape.kd_nodes = make_span(kd_nodes);
  const AmrBricks bricks = make_amr_bricks(make_span(var.patches), make_span(var.amr_values));
  shape.brick_starts = make_span(bricks.starts);
  shape.brick_ranges = make_span(bricks.ranges);
  HostStep step = HostStep::allocate(counts_of(shape), page_locked);
  step.step_index = product.step;
  step.time = product.time;
  step.field = field_name;
  step.domain = product.domain;
  step.value_min = var.value_min;
  step.value_max = var.value_max;
  step.block_count = static_cast<int32_t>(product.blocks.size());

  MutableStepView out = step.arrays();
  auto copy = [](auto& to, const auto& from) {
    HV_CHECK(to.size() == from.size());
    std::copy(from.begin(), from.end(), to.begin());
  };
  copy(out.vertex_values, shape.vertex_values);
  copy(out.vertex_gradients, shape.vertex_gradients);
  copy(out.patches, shape.patches);
  copy(out.amr_values, shape.amr_values);
  copy(out.kd_nodes, shape.kd_nodes);
  copy(out.brick_starts, shape.brick_starts);
  copy(out.brick_ranges, shape.brick_ranges);
  // Block-local ids become global: vertices and tets of block b follow those of blocks 0..b-1.
  uint64_t vertex_at = 0, tet_at = 0, boundary_at = 0;
  for (size_t b = 0; b < product.blocks.size(); ++b) {
    const StepBlock& block = product.blocks[b];
    const int32_t vertex_base = static_cast<int32_t>(vertex_at);
    const int32_t tet_base = static_cast<int32_t>(tet_at);
    HV_CHECK(block.neighbors.size() == block.tets.size());
    std::copy(block.positions.begin(), block.positions.end(), out.vertices.begin() + vertex_at);
    for (size_t t = 0; t < block.tets.size(); ++t, ++tet_at) {
      const Tet& tet = block.tets[t];
      out.tets[tet_at] = {{tet.v[0] + vertex_base, tet.v[1] + vertex_base, tet.v[2] + vertex_base,
                           tet.v[3] + vertex_base}};
      TetNeighbors global = block.neighbors[t];
      for (int32_t& id : global.n) id = id < 0 ? -1 : id + tet_base;
      out.neighbors[tet_at] = global;
      out.tet_block[tet_at] = static_cast<int32_t>(b);
    }
    for (const BoundaryTriangle& tri : block.boundary) {
      out.boundary[boundary_at++] = {
          {tri.v[0] + vertex_base, tri.v[1] + vertex_base, tri.v[2] + vertex_base},
          tri.tet + tet_base};
    }
    vertex_at += block.positions.size();
  }
  HV_CHECK(vertex_at == vertex_total && tet_at == tet_total && boundary_at == boundary_total);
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
