// HostStep: the owner of one preprocessed time step in host memory. The store reader fills
// it, the preprocessor builds it, the cache holds it, and view() hands the renderer a StepView
// over its buffers. Field meanings are those of kernels/step_view.h.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/math.h"
#include "kernels/step_view.h"

namespace hv {

struct HostStep {
  int64_t step_index = 0;
  double time = 0.0;
  std::string field;  // the variable in vertex_values / amr_values

  std::vector<Vec3f> vertices;
  std::vector<Tet> tets;
  std::vector<TetNeighbors> neighbors;
  std::vector<int32_t> tet_block;
  std::vector<float> vertex_values;
  std::vector<Vec3f> vertex_gradients;
  std::vector<BoundaryTriangle> boundary;
  std::vector<AmrPatchView> patches;
  std::vector<float> amr_values;
  std::vector<KdNode> kd_nodes;
  Box3f domain;
  float value_min = 0.0f;
  float value_max = 0.0f;
  int32_t block_count = 0;

  StepView view() const {
    StepView v;
    v.vertices = make_span(vertices);
    v.tets = make_span(tets);
    v.neighbors = make_span(neighbors);
    v.tet_block = make_span(tet_block);
    v.vertex_values = make_span(vertex_values);
    v.vertex_gradients = make_span(vertex_gradients);
    v.boundary = make_span(boundary);
    v.patches = make_span(patches);
    v.amr_values = make_span(amr_values);
    v.kd_nodes = make_span(kd_nodes);
    v.domain = domain;
    v.value_min = value_min;
    v.value_max = value_max;
    v.block_count = block_count;
    return v;
  }

  uint64_t bytes() const {
    return vertices.size() * sizeof(Vec3f) + tets.size() * sizeof(Tet) +
           neighbors.size() * sizeof(TetNeighbors) + tet_block.size() * sizeof(int32_t) +
           vertex_values.size() * sizeof(float) + vertex_gradients.size() * sizeof(Vec3f) +
           boundary.size() * sizeof(BoundaryTriangle) + patches.size() * sizeof(AmrPatchView) +
           amr_values.size() * sizeof(float) + kd_nodes.size() * sizeof(KdNode);
  }
};

}  // namespace hv
