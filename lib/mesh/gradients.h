// Per-vertex gradients by weighted least-squares regression over each vertex's neighbours
// (Correa, Hero, Ma 2011): exact for linear fields; a neighbourhood too degenerate for a stable
// fit widens to the second ring, then falls back (counted).
#pragma once

#include <cstdint>
#include <vector>

#include "core/math.h"
#include "kernels/step_view.h"

namespace hv {

// Vertex-to-vertex adjacency (CSR) of a tetrahedral mesh, built once and reused per field.
struct VertexAdjacency {
  std::vector<int64_t> offsets;  // vertex v's neighbours: ids[offsets[v] .. offsets[v+1])
  std::vector<int32_t> ids;
};
VertexAdjacency build_vertex_adjacency(const std::vector<Tet>& tets, uint64_t vertex_count);

struct GradientStats {
  uint64_t widened = 0;    // fits that needed the second ring
  uint64_t fallbacks = 0;  // vertices whose gradient fell back to zero / the mean of neighbours
};

std::vector<Vec3f> vertex_gradients(const std::vector<Vec3d>& points,
                                    const VertexAdjacency& adjacency,
                                    const std::vector<float>& values,
                                    GradientStats* stats = nullptr);

}  // namespace hv
