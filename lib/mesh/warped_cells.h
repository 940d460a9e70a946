// What the tetrahedralization did with a block's warped cells: those whose split by the rule
// (DESIGN.md decision 4) has a non-positive tetrahedron. They are split another conforming way
// or, where none is positive, left out (docs/geometry.md); the counts go into the log, the
// step chunk's summary and hv-inspect --step.
#pragma once

#include <cstdint>
#include <string>
#include <type_traits>

namespace hv {

constexpr int kWarpedCellsListed = 5;

// Stored as is in a step chunk's summary section (docs/store-format.md): 136 bytes.
struct WarpedCellStats {
  uint64_t cells = 0;         // cells in the block
  uint64_t warped = 0;        // no positive split by the rule (a hexahedron: nor from its centre)
  uint64_t other_split = 0;   // of those: from another corner or along other diagonals
  uint64_t cell_point = 0;    // ... fanned from a point at the cell's centre
  uint64_t face_points = 0;   // ... with points at the centres of quad faces
  uint64_t dropped = 0;       // ... no positive split: left out of the tetrahedral grid
  uint64_t inverted = 0;      // of the dropped: zero or negative volume (tangled cells)
  uint64_t followers = 0;     // neighbours that changed their split to keep the faces conforming
  double warped_volume = 0;   // share of the block's volume in warped cells
  double dropped_volume = 0;  // share of the block's volume left out
  int64_t worst_cell = -1;    // the largest dropped cell, else the most warped one
  // The worst cell's share of the block's volume (dropped), or its rule split's smallest
  // tetrahedron over the split's total |volume| (split otherwise; -1 at worst).
  double worst_value = 0;
  int64_t listed[kWarpedCellsListed] = {-1, -1, -1, -1, -1};  // the first warped cells

  bool any() const { return warped > 0; }
  // The same cells treated the same way (the shares may differ by rounding: a moved block).
  bool same_cells(const WarpedCellStats& o) const;
};
static_assert(std::is_trivially_copyable_v<WarpedCellStats>);
static_assert(sizeof(WarpedCellStats) == 136);

// One line for the log and hv-inspect: "6 of 1415 cells (0.424 %, 0.0623 % of the volume)
// have no positive split by the rule: cells 1365, 1366, 1391, 1392, 1393, ...; 2 split from
// another corner or diagonal, 0 from a centre point, 4 with face points (5 neighbours
// followed), none left out; most warped: cell 1393 (...)".
std::string describe_warped_cells(const WarpedCellStats& stats);

}  // namespace hv
