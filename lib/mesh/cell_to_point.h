// Cell-centred near-body data moved to the vertices (the renderer interpolates per vertex):
// each vertex takes the volume-weighted mean of the cells around it, so a large cell weighs
// more than a sliver and a constant field stays constant.
#pragma once

#include <vector>

#include "mesh/hybrid_step.h"

namespace hv {

// Returns points * components floats, tuple-major like DataArray. Throws Error(invalid_input)
// naming the block and array when `cell_array` is not a cell array of this block.
// Non-finite cell values are skipped; a vertex with no finite contribution gets NaN.
std::vector<float> cell_to_point(const NearBodyBlock& block, const DataArray& cell_array);

}  // namespace hv
