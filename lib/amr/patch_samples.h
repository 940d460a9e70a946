// AMR patch data laid out for sampling: all patches' samples in one contiguous array, each
// patch with one ghost layer so trilinear sampling is continuous across same-level patch
// boundaries (cell-centred data) or shared nodes (point data). See AmrPatchView.
#pragma once

#include <string>
#include <vector>

#include "kernels/step_view.h"
#include "mesh/hybrid_step.h"

namespace hv {

// The patch table (independent of the field, given the association of the data).
std::vector<AmrPatchView> layout_patches(const AmrHierarchy& amr, Association association);

// The samples of `field` for that table (ghost layers filled from same-level neighbours, else
// the coarser level, else clamped at the domain boundary). Throws Error(invalid_input) when a
// patch lacks the field.
std::vector<float> gather_patch_samples(const AmrHierarchy& amr,
                                        const std::vector<AmrPatchView>& layout,
                                        const std::string& field);

}  // namespace hv
