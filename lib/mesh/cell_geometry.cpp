#include "mesh/cell_geometry.h"

#include <algorithm>
#include <utility>

namespace hv {

double tet_signed_volume(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d) {
  return dot(cross(b - a, c - a), d - a) / 6.0;
}

double cell_signed_volume(CellType type, const Vec3d* nodes) {
  const int count = cell_node_count(type);
  if (type == CellType::tetra) return tet_signed_volume(nodes[0], nodes[1], nodes[2], nodes[3]);
  Vec3d centroid;
  for (int i = 0; i < count; ++i) centroid += nodes[i];
  centroid = centroid / static_cast<double>(count);
  const CellFaces& faces = cell_faces(type);
  double volume = 0.0;
  for (int f = 0; f < faces.count; ++f) {
    const int* n = faces.nodes[f];
    // Outward face (a, b, c): the tetrahedron (a, b, c, centroid) is negative, so subtract.
    if (faces.size[f] == 3) {
      volume -= tet_signed_volume(nodes[n[0]], nodes[n[1]], nodes[n[2]], centroid);
      continue;
    }
    const double along_02 = tet_signed_volume(nodes[n[0]], nodes[n[1]], nodes[n[2]], centroid) +
                            tet_signed_volume(nodes[n[0]], nodes[n[2]], nodes[n[3]], centroid);
    const double along_13 = tet_signed_volume(nodes[n[0]], nodes[n[1]], nodes[n[3]], centroid) +
                            tet_signed_volume(nodes[n[1]], nodes[n[2]], nodes[n[3]], centroid);
    volume -= 0.5 * (along_02 + along_13);
  }
  return volume;
}

double flat_cell_volume(CellType type, const Vec3d* nodes) {
  Box3d box;
  for (int i = 0; i < cell_node_count(type); ++i) box.extend(nodes[i]);
  const Vec3d e = box.size();
  const double scale = std::max({e.x, e.y, e.z});
  return 1e-12 * scale * scale * scale;
}

void flip_cell_orientation(CellType type, int32_t* ids) {
  switch (type) {
    case CellType::tetra:
      std::swap(ids[1], ids[2]);
      break;
    case CellType::pyramid:
      std::swap(ids[1], ids[3]);
      break;
    case CellType::wedge:
      std::swap(ids[1], ids[2]);
      std::swap(ids[4], ids[5]);
      break;
    case CellType::hexahedron:
      for (int i = 0; i < 4; ++i) std::swap(ids[i], ids[i + 4]);
      break;
  }
}

}  // namespace hv
