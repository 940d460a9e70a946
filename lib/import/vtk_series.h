// Import of a VTK XML time series: a ParaView `.pvd` collection whose time steps hold near-body
// `.vtu` blocks (one per `part`, or one `.vtm` multiblock of them) and at most one off-body
// `.vthb` (vtkOverlappingAMR with its `.vti` patches). Either part may be absent.
//
// The `.pvd` is parsed directly (VTK has no reader for it); the data files go through VTK 9.1's
// XML readers, but only after their declared sizes were checked against the files, because
// VTK aborts the process on some corrupt binary data. Everything VTK returns is validated
// again (require_valid) before a step is handed on; one step is in memory at a time.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "mesh/hybrid_step.h"
#include "preprocess/import_options.h"

namespace hv {

struct SeriesStep {
  double time = 0.0;
  std::vector<std::string> near_body_files;  // .vtu or .vtm, in part order
  std::vector<std::string> near_body_names;  // one per file: the pvd `name`, else "part<N>"
  std::string amr_file;                      // .vthb, empty when the step has no AMR part
};

// Paths are absolute or relative to the current directory (the .pvd's directory is prepended
// to the relative names the .pvd holds).
struct Series {
  std::string path;
  std::vector<SeriesStep> steps;  // by increasing time
};

// Parses the .pvd: <DataSet timestep= part= file= [name=]> entries grouped by timestep.
// Throws Error(invalid_input) naming the file and line of what is wrong (not a collection, a
// missing attribute, an unknown file kind, two AMR files in one step, steps whose parts differ,
// a referenced file that does not exist).
Series open_series(const std::string& pvd_path);

struct ImportStats {
  uint64_t flipped_cells = 0;  // cells whose orientation was reversed (negative volume)
  uint64_t skipped_cells = 0;  // unsupported cells dropped (skip_unsupported_cells)
  uint64_t blanked_cells = 0;  // overset holes removed (IBLANK 0, vtkGhostType hidden)
  double seconds = 0;          // wall time of read_step
};

// Reads step `step` of the series into memory (counters are added to *stats): blocks in part order
// (a .vtm contributes its leaves in order), the AMR hierarchy with index boxes, ratios and arrays;
// orientation fixed by signed volume; index and time set. The result passed require_valid(). Arrays
// agree across the blocks of the step, across the AMR patches, and with step 0 (names, association,
// components), and block names agree with step 0; point counts may change from step to step
// (the caller decides whether it needs them fixed). Throws Error(invalid_input) naming the
// file and the defect.
HybridStep read_step(const Series& series, size_t step, const ImportOptions& options,
                     ImportStats* stats = nullptr);

// One entry per (name, association): a field held as point data near the body and as cell data
// off the body is listed twice.
struct FieldInfo {
  std::string name;
  Association association = Association::point;
  int components = 1;
  bool near_body = false;  // present in the near-body blocks
  bool amr = false;        // present in the AMR patches
  bool blanking = false;   // overset blanking (CGNS IBLANK): listed, stored only when asked for
};

// The arrays of a step, from the files' XML headers only (no heavy data is read).
std::vector<FieldInfo> list_fields(const Series& series, size_t step = 0);

}  // namespace hv
