// CGNS element types as hv takes them, and the node order between CGNS and VTK.
//
// CGNS numbers the nodes of its linear volume elements as VTK does for the tetrahedron, the
// pyramid and the hexahedron, but its PENTA_6 has the bottom triangle 1,2,3 counter-clockwise
// seen from the top (gmsh's prism), where VTK's wedge has it clockwise. A reader that passes
// PENTA_6 through unchanged (VTK 9.1's vtkCGNSReader does) hands every prism over inverted, so
// hv maps the node order per type here, and the signed-volume check after it finds nothing to
// fix in a well-formed file.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "mesh/cell_types.h"

namespace hv {

// What a CGNS element type is to hv.
enum class CgnsElementKind : uint8_t {
  cell,          // a linear volume element hv reads (TETRA_4, PYRA_5, PENTA_6, HEXA_8)
  lower,         // a point, edge or face element (boundary patches): not a cell, skipped
  higher_order,  // a volume element with mid-edge/face/volume nodes (TETRA_10, HEXA_27, ...)
  polyhedral,    // NGON_n, NFACE_n
  mixed,         // MIXED: each element carries its own type
  unknown,       // not a type the CGNS library names
};

struct CgnsElementInfo {
  CgnsElementKind kind = CgnsElementKind::unknown;
  int node_count = 0;            // nodes per element (0 for MIXED and the polyhedra)
  std::optional<CellType> cell;  // the VTK cell type, for kind == cell
  std::string name;              // the CGNS name ("PENTA_6")
};

// `type` is a CGNS ElementType_t value (TETRA_4 = 10, ...).
CgnsElementInfo cgns_element_info(int type);

// The CGNS ElementType_t value of a VTK cell type, for writers.
int cgns_element_type(CellType type);

// The position in a CGNS element's node list of each VTK node: vtk[k] = cgns[order[k]].
// The permutation is its own inverse for every type, so writers use it the same way.
const int* cgns_to_vtk_order(CellType type);

}  // namespace hv
