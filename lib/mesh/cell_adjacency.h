// Which cells of a mixed-element block share a face with a given cell. Built on demand by the
// passes that look at the neighbours of a few cells (orientation repair, warped-cell repair):
// the cells around every point in compressed rows, then a face is matched by its point set.
#pragma once

#include <cstdint>
#include <vector>

#include "mesh/hybrid_step.h"

namespace hv {

struct PointCells {
  std::vector<uint64_t> offsets;  // point p's cells are cells[offsets[p] .. offsets[p + 1])
  std::vector<uint32_t> cells;
};

// Cells with an unknown type or wrong size are left out (the validator names them).
PointCells build_point_cells(const NearBodyBlock& block);

// Another cell with a face on exactly the points of `face` (global ids, 3 or 4 of them).
struct FaceNeighbour {
  int64_t cell = -1;  // -1: none
  int face = -1;      // its local face index (cell_faces order)
  // Whether the neighbour's outward face runs the same way round as `face`. Two consistently
  // oriented cells see their shared face in opposite directions.
  bool same_winding = false;
  // For a quad: some other cell has a triangular face on three of its points (a neighbour
  // that has already cut the quad one way, so its diagonal cannot change).
  bool touched_by_triangle = false;
};
FaceNeighbour face_neighbour(const NearBodyBlock& block, const PointCells& point_cells,
                             uint64_t cell, const int32_t* face, int face_size);

}  // namespace hv
