#include "mesh/cell_adjacency.h"

#include <algorithm>

#include "core/error.h"
#include "mesh/cell_types.h"

namespace hv {

namespace {

bool usable(const NearBodyBlock& block, uint64_t cell) {
  const auto type = cell_type_from_vtk(block.cell_types[cell]);
  if (!type || block.cell_size(cell) != cell_node_count(*type)) return false;
  const int32_t* ids = block.cell_nodes(cell);
  for (int i = 0; i < block.cell_size(cell); ++i)
    if (ids[i] < 0 || static_cast<uint64_t>(ids[i]) >= block.points.size()) return false;
  return true;
}

bool contains(const int32_t* ids, int count, int32_t id) {
  return std::find(ids, ids + count, id) != ids + count;
}

// Whether the cyclic sequences a and b (same point set, `size` entries) run the same way.
bool same_direction(const int32_t* a, const int32_t* b, int size) {
  int start = 0;
  while (b[start] != a[0]) ++start;
  return b[(start + 1) % size] == a[1];
}

}  // namespace

PointCells build_point_cells(const NearBodyBlock& block) {
  const uint64_t cell_count = block.cell_count();
  HV_CHECK_MSG(cell_count < UINT32_MAX, "block '{}': {} cells exceed 32-bit cell ids", block.name,
               cell_count);
  PointCells out;
  out.offsets.assign(block.points.size() + 1, 0);
  for (uint64_t c = 0; c < cell_count; ++c) {
    if (!usable(block, c)) continue;
    const int32_t* ids = block.cell_nodes(c);
    for (int i = 0; i < block.cell_size(c); ++i) ++out.offsets[static_cast<size_t>(ids[i]) + 1];
  }
  for (size_t p = 0; p + 1 < out.offsets.size(); ++p) out.offsets[p + 1] += out.offsets[p];
  out.cells.resize(out.offsets.back());
  std::vector<uint64_t> next(out.offsets.begin(), out.offsets.end() - 1);
  for (uint64_t c = 0; c < cell_count; ++c) {
    if (!usable(block, c)) continue;
    const int32_t* ids = block.cell_nodes(c);
    for (int i = 0; i < block.cell_size(c); ++i)
      out.cells[next[static_cast<size_t>(ids[i])]++] = static_cast<uint32_t>(c);
  }
  return out;
}

FaceNeighbour face_neighbour(const NearBodyBlock& block, const PointCells& point_cells,
                             uint64_t cell, const int32_t* face, int face_size) {
  FaceNeighbour found;
  // Every triangle on three of a quad's points holds point 0 or point 2, so the cells around
  // those two points are all the candidates.
  const int scans = face_size == 4 ? 2 : 1;
  for (int scan = 0; scan < scans; ++scan) {
    const auto around = static_cast<size_t>(face[scan * 2]);
    for (uint64_t k = point_cells.offsets[around]; k < point_cells.offsets[around + 1]; ++k) {
      const uint64_t other = point_cells.cells[k];
      if (other == cell) continue;
      const CellType type = static_cast<CellType>(block.cell_types[other]);
      const CellFaces& faces = cell_faces(type);
      const int32_t* ids = block.cell_nodes(other);
      for (int f = 0; f < faces.count; ++f) {
        int32_t points[4];
        int inside = 0;
        for (int i = 0; i < faces.size[f]; ++i) {
          points[i] = ids[faces.nodes[f][i]];
          inside += contains(face, face_size, points[i]) ? 1 : 0;
        }
        if (faces.size[f] == face_size && inside == face_size) {
          if (found.cell < 0) {
            found.cell = static_cast<int64_t>(other);
            found.face = f;
            found.same_winding = same_direction(face, points, face_size);
          }
        } else if (face_size == 4 && faces.size[f] == 3 && inside == 3) {
          found.touched_by_triangle = true;
        }
      }
    }
  }
  return found;
}

}  // namespace hv
