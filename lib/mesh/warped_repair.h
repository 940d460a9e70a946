// The search behind tetrahedralize() for cells the rule cannot split (docs/geometry.md): other
// cuts of their quad faces where the face lies on the block boundary or the neighbour can
// follow, a point at the cell's centre, points at quad-face centres (shared with the
// neighbour, which then splits around them too). Cells are repaired one at a time in
// ascending order, so the result is deterministic; each change is checked against every cell
// it touches.
#pragma once

#include <array>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "mesh/cell_split.h"
#include "mesh/hybrid_step.h"

namespace hv {

// A quad face by its four global point ids, ascending.
using QuadKey = std::array<int32_t, 4>;
struct QuadKeyHash {
  size_t operator()(const QuadKey& k) const {
    uint64_t h = 1469598103934665603ull;
    for (int32_t v : k) h = (h ^ static_cast<uint32_t>(v)) * 1099511628211ull;
    return static_cast<size_t>(h);
  }
};
QuadKey quad_key(const int32_t* global, const int* face_nodes);

// How a quad face is cut where it differs from the rule.
enum class QuadCut : uint8_t { other_diagonal = 1, centre = 2 };

struct RepairResult {
  // Cells whose split is not the one the rule (and a hexahedron's centre point) gives: the
  // repaired cells and the neighbours that followed them; count 0: the cell is left out.
  std::unordered_map<uint64_t, CellSplit> splits;
  std::unordered_map<QuadKey, QuadCut, QuadKeyHash> cuts;
  // The quad faces that carry a centre point, in the order they were made (point order), each
  // with the cell whose repair made it.
  std::vector<std::pair<QuadKey, uint64_t>> face_points;
  uint64_t other_split = 0, cell_point = 0, face_point_cells = 0, dropped = 0, inverted = 0,
           followers = 0;
  bool gave_up = false;  // more cells left out than max_dropped: the rest were not tried
};

// `warped`: the cells without a positive split by the rule, ascending. `volumes`: every cell's
// signed volume (cell_signed_volume). Stops once more than `max_dropped` cells are left out.
RepairResult repair_warped_cells(const NearBodyBlock& block, const std::vector<uint64_t>& warped,
                                 const std::vector<double>& volumes, uint64_t max_dropped);

// The cuts of `cell`'s faces given the repairs so far.
FaceCuts repaired_cuts(const RepairResult& repair, CellType type, const int32_t* global);

}  // namespace hv
