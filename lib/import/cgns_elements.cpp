#include "import/cgns_elements.h"

#include <cgnslib.h>

namespace hv {

CgnsElementInfo cgns_element_info(int type) {
  CgnsElementInfo info;
  if (type < 0 || type >= NofValidElementTypes) return info;
  const auto cg_type = static_cast<CGNS_ENUMT(ElementType_t)>(type);
  info.name = cg_ElementTypeName(cg_type);
  int npe = 0;
  if (cg_npe(cg_type, &npe) == CG_OK) info.node_count = npe;
  switch (cg_type) {
    case CGNS_ENUMV(TETRA_4):
      info.kind = CgnsElementKind::cell;
      info.cell = CellType::tetra;
      return info;
    case CGNS_ENUMV(PYRA_5):
      info.kind = CgnsElementKind::cell;
      info.cell = CellType::pyramid;
      return info;
    case CGNS_ENUMV(PENTA_6):
      info.kind = CgnsElementKind::cell;
      info.cell = CellType::wedge;
      return info;
    case CGNS_ENUMV(HEXA_8):
      info.kind = CgnsElementKind::cell;
      info.cell = CellType::hexahedron;
      return info;
    case CGNS_ENUMV(MIXED):
      info.kind = CgnsElementKind::mixed;
      return info;
    case CGNS_ENUMV(NGON_n):
    case CGNS_ENUMV(NFACE_n):
      info.kind = CgnsElementKind::polyhedral;
      return info;
    case CGNS_ENUMV(ElementTypeNull):
    case CGNS_ENUMV(ElementTypeUserDefined):
      info.kind = CgnsElementKind::unknown;
      return info;
    default:
      break;
  }
  // Everything else is a point, an edge, a face or a higher-order volume element; the name
  // says which family it belongs to.
  const std::string& n = info.name;
  const bool volume = n.rfind("TETRA", 0) == 0 || n.rfind("PYRA", 0) == 0 ||
                      n.rfind("PENTA", 0) == 0 || n.rfind("HEXA", 0) == 0;
  info.kind = volume ? CgnsElementKind::higher_order : CgnsElementKind::lower;
  return info;
}

int cgns_element_type(CellType type) {
  switch (type) {
    case CellType::tetra:
      return CGNS_ENUMV(TETRA_4);
    case CellType::pyramid:
      return CGNS_ENUMV(PYRA_5);
    case CellType::wedge:
      return CGNS_ENUMV(PENTA_6);
    case CellType::hexahedron:
      return CGNS_ENUMV(HEXA_8);
  }
  return CGNS_ENUMV(ElementTypeNull);
}

const int* cgns_to_vtk_order(CellType type) {
  static constexpr int kIdentity[8] = {0, 1, 2, 3, 4, 5, 6, 7};
  // PENTA_6 -> VTK wedge: the same triangles with the other winding.
  static constexpr int kWedge[6] = {0, 2, 1, 3, 5, 4};
  return type == CellType::wedge ? kWedge : kIdentity;
}

}  // namespace hv
