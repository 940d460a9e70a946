// The linear cell types of the near-body grid, with VTK's type ids and node order everywhere
// (DESIGN.md decision 3), so imported data needs no remapping.
//
// Node order (VTK):
//   tetra (10):      0,1,2 a triangle, 3 the apex; positive when 3 lies on the side where
//                    0,1,2 run counter-clockwise.
//   hexahedron (12): 0-3 the bottom quad, 4-7 the top (4 above 0); bottom counter-clockwise
//                    seen from the top.
//   wedge (13):      0,1,2 the bottom triangle, 3,4,5 the top (3 above 0); VTK's wedge has
//                    the bottom *clockwise* seen from the top, the opposite of gmsh's prism.
//   pyramid (14):    0-3 the base quad, counter-clockwise seen from the apex 4.
#pragma once

#include <cstdint>
#include <optional>

namespace hv {

enum class CellType : uint8_t {
  tetra = 10,
  hexahedron = 12,
  wedge = 13,
  pyramid = 14,
};

// The cell type for a VTK type id, or nothing for an id hv does not support.
std::optional<CellType> cell_type_from_vtk(int vtk_id);
const char* cell_type_name(CellType type);
// Name for any VTK type id ("tetra", "quadratic tetra", "vtk cell type 42").
const char* vtk_cell_type_name(int vtk_id);
int cell_node_count(CellType type);

// Faces of each type with outward orientation (counter-clockwise seen from outside), as local
// node indices; triangles have face_size 3 and quads 4.
struct CellFaces {
  int count;
  int size[6];
  int nodes[6][4];
};
const CellFaces& cell_faces(CellType type);

}  // namespace hv
