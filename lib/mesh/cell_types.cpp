#include "mesh/cell_types.h"

namespace hv {

std::optional<CellType> cell_type_from_vtk(int vtk_id) {
  switch (vtk_id) {
    case 10:
      return CellType::tetra;
    case 12:
      return CellType::hexahedron;
    case 13:
      return CellType::wedge;
    case 14:
      return CellType::pyramid;
    default:
      return std::nullopt;
  }
}

const char* cell_type_name(CellType type) {
  switch (type) {
    case CellType::tetra:
      return "tetra";
    case CellType::hexahedron:
      return "hexahedron";
    case CellType::wedge:
      return "wedge";
    case CellType::pyramid:
      return "pyramid";
  }
  return "unknown";
}

const char* vtk_cell_type_name(int vtk_id) {
  switch (vtk_id) {
    case 0:
      return "empty cell";
    case 1:
      return "vertex";
    case 2:
      return "poly vertex";
    case 3:
      return "line";
    case 4:
      return "poly line";
    case 5:
      return "triangle";
    case 6:
      return "triangle strip";
    case 7:
      return "polygon";
    case 8:
      return "pixel";
    case 9:
      return "quad";
    case 10:
      return "tetra";
    case 11:
      return "voxel";
    case 12:
      return "hexahedron";
    case 13:
      return "wedge";
    case 14:
      return "pyramid";
    case 15:
      return "pentagonal prism";
    case 16:
      return "hexagonal prism";
    case 24:
      return "quadratic tetra";
    case 25:
      return "quadratic hexahedron";
    case 26:
      return "quadratic wedge";
    case 27:
      return "quadratic pyramid";
    case 42:
      return "polyhedron";
    default:
      return "unsupported vtk cell type";
  }
}

int cell_node_count(CellType type) {
  switch (type) {
    case CellType::tetra:
      return 4;
    case CellType::hexahedron:
      return 8;
    case CellType::wedge:
      return 6;
    case CellType::pyramid:
      return 5;
  }
  return 0;
}

const CellFaces& cell_faces(CellType type) {
  static const CellFaces kTetra = {4, {3, 3, 3, 3}, {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}}};
  static const CellFaces kHexahedron = {
      6,
      {4, 4, 4, 4, 4, 4},
      {{0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4}, {3, 7, 6, 2}, {0, 3, 2, 1}, {4, 5, 6, 7}}};
  static const CellFaces kWedge = {
      5, {3, 3, 4, 4, 4}, {{0, 1, 2}, {3, 5, 4}, {0, 3, 4, 1}, {1, 4, 5, 2}, {2, 5, 3, 0}}};
  static const CellFaces kPyramid = {
      5, {4, 3, 3, 3, 3}, {{0, 3, 2, 1}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}}};
  switch (type) {
    case CellType::tetra:
      return kTetra;
    case CellType::hexahedron:
      return kHexahedron;
    case CellType::wedge:
      return kWedge;
    case CellType::pyramid:
      return kPyramid;
  }
  return kTetra;
}

}  // namespace hv
