// Geometry of single cells: signed volume (positive for VTK's orientation) and the node
// permutation that turns an inverted cell into a positive one.
#pragma once

#include <cstdint>

#include "core/math.h"
#include "mesh/cell_types.h"

namespace hv {

double tet_signed_volume(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d);

// Signed volume of a cell given its nodes in VTK order, positive for a correctly oriented cell:
// the volume VTK's interpolation gives the cell (trilinear hexahedron, wedge and pyramid with
// bilinear quad faces). By the divergence theorem it is a sum over the outward faces, and a
// bilinear quad contributes exactly the mean of its two triangulations. Splitting each quad
// along one diagonal instead misjudges warped cells: a flat pyramid over a warped base can
// come out negative that way while VTK and the mesh generator measure it positive.
double cell_signed_volume(CellType type, const Vec3d* nodes);

// The volume at or below which a cell counts as flat: 1e-12 of the cube of its bounding box's
// longest edge (scale-free, far below any real cell, far above rounding).
double flat_cell_volume(CellType type, const Vec3d* nodes);

// Reorders `ids` (VTK order, cell_node_count(type) entries) in place so that the cell's
// orientation is reversed: tetra swaps 1,2; pyramid reverses the base; wedge swaps its two
// triangles' winding; hexahedron swaps bottom and top.
void flip_cell_orientation(CellType type, int32_t* ids);

}  // namespace hv
