#include "mesh/cell_orientation.h"

#include <atomic>

#include "core/parallel.h"
#include "mesh/cell_adjacency.h"
#include "mesh/cell_geometry.h"

namespace hv {

namespace {

// +1 / -1 by the sign of the cell's volume, 0 for zero volume or a cell that cannot be measured.
int8_t volume_sign(const NearBodyBlock& block, uint64_t cell) {
  const auto type = cell_type_from_vtk(block.cell_types[cell]);
  const int size = block.cell_size(cell);
  if (!type || size != cell_node_count(*type)) return 0;
  const int32_t* ids = block.cell_nodes(cell);
  Vec3d nodes[8];
  for (int k = 0; k < size; ++k) {
    if (ids[k] < 0 || static_cast<uint64_t>(ids[k]) >= block.points.size()) return 0;
    nodes[k] = block.points[static_cast<size_t>(ids[k])];
  }
  const double volume = cell_signed_volume(*type, nodes);
  if (!(std::abs(volume) > flat_cell_volume(*type, nodes))) return 0;  // flat: no side to fix
  return volume > 0 ? 1 : -1;
}

}  // namespace

OrientationFix orient_cells(NearBodyBlock& block) {
  const auto cell_count = static_cast<int64_t>(block.cell_count());
  std::vector<int8_t> sign(static_cast<size_t>(cell_count));
  std::atomic<uint64_t> negative{0};
  parallel_for(
      0, cell_count,
      [&](int64_t c) {
        sign[static_cast<size_t>(c)] = volume_sign(block, static_cast<uint64_t>(c));
        if (sign[static_cast<size_t>(c)] < 0) negative.fetch_add(1, std::memory_order_relaxed);
      },
      4096);
  OrientationFix fix;
  if (negative.load() == 0) return fix;

  // Decide every cell from the original orientations, then flip: the result does not depend
  // on the order. A face shared with a positive cell votes: same winding (inconsistent) for a
  // flip, opposite winding (consistent) for a tangled cell.
  const PointCells point_cells = build_point_cells(block);
  std::vector<uint8_t> flip(static_cast<size_t>(cell_count), 0);
  parallel_for(
      0, cell_count,
      [&](int64_t c) {
        if (sign[static_cast<size_t>(c)] >= 0) return;
        const auto cell = static_cast<uint64_t>(c);
        const CellType type = static_cast<CellType>(block.cell_types[cell]);
        const CellFaces& faces = cell_faces(type);
        const int32_t* ids = block.cell_nodes(cell);
        int for_flip = 0, against = 0;
        for (int f = 0; f < faces.count; ++f) {
          int32_t face[4];
          for (int i = 0; i < faces.size[f]; ++i) face[i] = ids[faces.nodes[f][i]];
          const FaceNeighbour n = face_neighbour(block, point_cells, cell, face, faces.size[f]);
          if (n.cell < 0 || sign[static_cast<size_t>(n.cell)] <= 0) continue;
          (n.same_winding ? for_flip : against) += 1;
        }
        flip[static_cast<size_t>(c)] = for_flip >= against ? 1 : 0;
      },
      256);
  for (int64_t c = 0; c < cell_count; ++c) {
    if (sign[static_cast<size_t>(c)] >= 0) continue;
    if (flip[static_cast<size_t>(c)]) {
      const auto cell = static_cast<uint64_t>(c);
      flip_cell_orientation(static_cast<CellType>(block.cell_types[cell]),
                            block.connectivity.data() + block.cell_offsets[cell]);
      ++fix.flipped;
    } else {
      ++fix.inverted;
    }
  }
  return fix;
}

}  // namespace hv
