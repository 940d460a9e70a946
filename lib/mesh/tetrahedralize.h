// Conforming tetrahedralization of a mixed-element block (DESIGN.md decision 4): each
// quadrilateral face is cut along the diagonal through its smallest global vertex index
// (Dompierre et al. 1999), so neighbouring cells agree; a hexahedron whose face diagonals admit
// no split gets one Steiner point at its centre. A warped cell that even so has a non-positive
// tetrahedron is split another way that still conforms (other diagonals, a centre point, face
// points) or, failing all, left out; docs/geometry.md has the rules and their cost.
#pragma once

#include <cstdint>
#include <vector>

#include "core/math.h"
#include "kernels/step_view.h"
#include "mesh/hybrid_step.h"
#include "mesh/warped_cells.h"

namespace hv {

struct TetrahedralizeOptions {
  // Refuse (Error(invalid_input)) any cell the rule cannot split, as hv did before it learned
  // to split warped cells otherwise (hv-preprocess --strict-cells).
  bool strict_cells = false;
};

// Limits past which a block is not warped but garbage, and refused with the cells named:
// more than kRepairLimit of its cells (and more than kRepairAllowance) without a split by the
// rule, so that no repair is tried; or more than kDropLimit of its cells or of its volume left
// out.
constexpr double kRepairLimit = 0.05;
constexpr uint64_t kRepairAllowance = 16;
constexpr double kDropLimit = 0.01;

struct TetBlock {
  std::vector<Vec3d> points;      // the block's points, then the Steiner points
  std::vector<Tet> tets;          // positive orientation
  std::vector<int32_t> tet_cell;  // source cell of each tetrahedron
  // For each Steiner point: the cell whose split added it, and the points its value comes
  // from with their weights (a cell point: the cell's nodes, VTK's interpolation weights there;
  // a face point: the quad's 4 nodes, a quarter each): steiner_nodes[steiner_offsets[s] ..
  // steiner_offsets[s + 1]).
  std::vector<int32_t> steiner_cell;
  std::vector<uint32_t> steiner_offsets{0};
  std::vector<int32_t> steiner_nodes;
  std::vector<double> steiner_weights;
  uint64_t source_point_count = 0;  // points before the Steiner points
  WarpedCellStats warped;
};

// Throws hv::Error(invalid_input) naming the block and cells for a cell of unknown type or bad
// point ids, and for warped cells past the limits above (or any with options.strict_cells).
TetBlock tetrahedralize(const NearBodyBlock& block, const TetrahedralizeOptions& options = {});

// Point values extended to the Steiner points (each its source points' weighted values).
std::vector<float> extend_to_steiner_points(const TetBlock& tets, const NearBodyBlock& block,
                                            const std::vector<float>& point_values);

}  // namespace hv
