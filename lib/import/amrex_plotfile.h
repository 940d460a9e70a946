// Off-body input from AMReX plotfiles (the "HyperCLaw-V1.1" layout that AMReX's
// WriteMultiLevelPlotfile writes), read directly: a plotfile is a directory with
//   Header             variables, time, levels, problem box, refinement ratios, cell sizes,
//                      and per level its grids' physical bounds and "Level_<l>/Cell";
//   Level_<l>/Cell_H   the level's MultiFab header: components, ghost width, the box array
//                      and where each box's FAB lies ("FabOnDisk: Cell_D_00000 <offset>");
//   Level_<l>/Cell_D_* FABs: a text line "FAB (<real descriptor>)(<box>) <ncomp>" and then the
//                      values, one component after the other, x fastest.
// Values are cell-centred; components "x_<v>, y_<v>, z_<v>" (or "<v>X/Y/Z") become the vector
// "<v>". Everything is checked against everything else before use (counts, boxes against the
// Header's bounds, spacing against the refinement ratios, FAB offsets and sizes against the
// files); a defect is Error(invalid_input) naming the file, the line or box, and what is wrong.
#pragma once

#include <string>
#include <vector>

#include "import/field_tools.h"
#include "import/vtk_series.h"
#include "mesh/hybrid_step.h"

namespace hv {

struct PlotfileLevel {
  std::vector<IndexBox> boxes;  // as the Header's physical bounds give them
  std::string cell_prefix;      // "Level_0/Cell"
};

struct PlotfileInfo {
  std::string path;  // the plotfile directory
  double time = 0;
  std::vector<std::string> variables;
  Vec3d prob_lo, prob_hi;
  std::vector<int32_t> refinement_ratios;  // [l]: between level l and l + 1
  std::vector<IndexBox> domains;           // per level
  std::vector<Vec3d> cell_sizes;           // per level
  std::vector<PlotfileLevel> levels;
};

// Parses and checks `dir`/Header (no FAB data is read).
PlotfileInfo read_plotfile_header(const std::string& dir);

// The fields of a plotfile (cell data off the body).
std::vector<FieldInfo> plotfile_fields(const PlotfileInfo& info);

// Reads the hierarchy: every level's boxes and the fields `fields` names (all when empty; a
// "<v>_magnitude" in `fields` reads "<v>" when `magnitudes` lists it). Validated as a
// HybridStep's AMR part.
AmrHierarchy read_plotfile(const PlotfileInfo& info, const std::vector<std::string>& fields,
                           const std::vector<std::string>& magnitudes);

}  // namespace hv
