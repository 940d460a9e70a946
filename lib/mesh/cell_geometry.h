// Geometry of single cells: signed volume (positive for VTK's orientation) and the node
// permutation that turns an inverted cell into a positive one.
#pragma once

#include <cstdint>

#include "core/math.h"
#include "mesh/cell_types.h"

namespace hv {

double tet_signed_volume(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d);

// Signed volume of a cell given its nodes in VTK order: the sum over its outward faces (quads
// split along 0-2) of the tetrahedra they span with the cell's centroid. Exact for planar
// faces; positive for a correctly oriented cell.
double cell_signed_volume(CellType type, const Vec3d* nodes);

// Reorders `ids` (VTK order, cell_node_count(type) entries) in place so that the cell's
// orientation is reversed: tetra swaps 1,2; pyramid reverses the base; wedge swaps its two
// triangles' winding; hexahedron swaps bottom and top.
void flip_cell_orientation(CellType type, int32_t* ids);

}  // namespace hv
