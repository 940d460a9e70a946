// hv-synth's off-body output for --format cgns: one AMReX plotfile per step (HyperCLaw-V1.1:
// Header, Level_<l>/Cell_H, Level_<l>/Cell_D_00000 of little-endian doubles), as AMReX's
// WriteMultiLevelPlotfile lays it out, so that AMReX's own tools and hv's reader
// (import/amrex_plotfile.h) both read it. Cell arrays only (plotfiles are cell-centred);
// 3-component arrays are written as x_<v>, y_<v>, z_<v>.
#pragma once

#include <cstdint>
#include <string>

#include "mesh/hybrid_step.h"

namespace hv {

// Writes `amr` at `time` into the directory `dir` (created; it must not exist yet) and returns
// the bytes written. Error(runtime) on I/O failure, Error(usage) for point arrays.
uint64_t write_plotfile(const AmrHierarchy& amr, double time, int64_t step, const std::string& dir);

}  // namespace hv
