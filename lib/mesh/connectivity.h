// Face connectivity of a tetrahedral block (decision 5): the tetrahedron across each face,
// face i opposite vertex i, -1 on the block boundary; and the boundary triangles.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "kernels/step_view.h"

namespace hv {

// Throws hv::Error(invalid_input) naming `where` and the tetrahedra when a face is shared by
// more than two tetrahedra.
std::vector<TetNeighbors> build_connectivity(const std::vector<Tet>& tets, uint64_t vertex_count,
                                             const std::string& where);

// The same result as build_connectivity(tets, ...), from an earlier mesh whose neighbours are
// known (the base step): `previous[t]` is the index of a tet identical to tets[t] (the same four
// ids in the same order) among the earlier tets, or -1 for a new tet; `previous_neighbors` are
// the earlier tets' neighbours, from a mesh with no non-manifold face. Costs a pass over the
// tets plus a sort of the faces that changed (and of the earlier boundary), so a block that
// moved, or lost or gained a few cells, takes a fraction of a full build.
std::vector<TetNeighbors> update_connectivity(const std::vector<Tet>& tets, uint64_t vertex_count,
                                              const std::vector<TetNeighbors>& previous_neighbors,
                                              const std::vector<int64_t>& previous,
                                              const std::string& where);

// Boundary faces, counter-clockwise seen from outside, with their tetrahedron.
std::vector<BoundaryTriangle> boundary_triangles(const std::vector<Tet>& tets,
                                                 const std::vector<TetNeighbors>& neighbors);

}  // namespace hv
