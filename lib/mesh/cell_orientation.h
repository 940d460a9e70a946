// Orientation of imported cells (DESIGN.md: whatever the source, compute each cell's signed
// volume and fix its orientation). A cell with negative volume is either written in the other
// handedness (gmsh's prism in VTK order, a mirrored hexahedron), which flipping repairs, or
// tangled by its generator (its apex pushed through its base), which flipping would make worse:
// its faces already run opposite to its neighbours' as in a consistent mesh, and flipped they
// would not. The neighbours tell the two apart.
#pragma once

#include <cstdint>

#include "mesh/hybrid_step.h"

namespace hv {

struct OrientationFix {
  uint64_t flipped = 0;   // reversed: written in the other handedness
  uint64_t inverted = 0;  // left as they are: tangled (the tetrahedralization drops them)
};

// Flips, in place, each cell of negative volume (cell_signed_volume) unless its faces shared
// with positive cells run consistently with those cells (then it is inverted and kept). A cell
// without a positive neighbour is flipped. Cells of unknown type or size are left alone.
OrientationFix orient_cells(NearBodyBlock& block);

}  // namespace hv
