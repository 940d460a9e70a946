// Face connectivity of a tetrahedral block (decision 5): the tetrahedron across each face,
// face i opposite vertex i, -1 on the block boundary; and the boundary triangles.
#pragma once

#include <string>
#include <vector>

#include "kernels/step_view.h"

namespace hv {

// Throws hv::Error(invalid_input) naming `where` and the tetrahedra when a face is shared by
// more than two tetrahedra.
std::vector<TetNeighbors> build_connectivity(const std::vector<Tet>& tets, uint64_t vertex_count,
                                             const std::string& where);

// Boundary faces, counter-clockwise seen from outside, with their tetrahedron.
std::vector<BoundaryTriangle> boundary_triangles(const std::vector<Tet>& tets,
                                                 const std::vector<TetNeighbors>& neighbors);

}  // namespace hv
