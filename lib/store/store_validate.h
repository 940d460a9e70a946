// Structural checks of an assembled step, the invariants the renderer relies on: index ranges
// of tets, neighbours, boundary and KD-tree nodes, per-block neighbours, value counts, patch
// extents. The reader runs them on every step it hands out; hv-inspect --verify runs the same.
#pragma once

#include <string>
#include <vector>

#include "kernels/step_view.h"

namespace hv {

// Messages naming `where` and the element; empty when sound. At most `limit` messages.
std::vector<std::string> check_step(const StepView& step, const std::string& where,
                                    size_t limit = 10);

// Throws Error(corrupt_store) with the first problem.
void require_sound_step(const StepView& step, const std::string& where);

}  // namespace hv
