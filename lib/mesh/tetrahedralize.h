// Conforming tetrahedralization of a mixed-element block (DESIGN.md decision 4): each
// quadrilateral face is cut along the diagonal through its smallest global vertex index
// (Dompierre et al. 1999), so neighbouring cells agree; a hexahedron whose face diagonals admit
// no split gets one Steiner point at its centre.
#pragma once

#include <cstdint>
#include <vector>

#include "core/math.h"
#include "kernels/step_view.h"
#include "mesh/hybrid_step.h"

namespace hv {

struct TetBlock {
  std::vector<Vec3d> points;  // the block's points, then one Steiner point per hex that needs one
  std::vector<Tet> tets;      // positive orientation
  std::vector<int32_t> tet_cell;      // source cell of each tetrahedron
  std::vector<int32_t> steiner_cell;  // for each appended point, the hexahedron whose centre it is
  uint64_t source_point_count = 0;    // points before the Steiner points
};

// Throws hv::Error(invalid_input) naming the block and cells when a cell cannot be split.
TetBlock tetrahedralize(const NearBodyBlock& block);

// Point values extended to the Steiner points (each the mean of its hexahedron's nodes).
std::vector<float> extend_to_steiner_points(const TetBlock& tets, const NearBodyBlock& block,
                                            const std::vector<float>& point_values);

}  // namespace hv
