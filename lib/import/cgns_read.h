// Near-body input from CGNS files, read through the CGNS library (Debian's libcgns 3.4; see
// docs/dependencies.md for why not VTK's vtkCGNSReader).
//
// A CGNS file is one series: the first base with CellDimension 3; each zone is one near-body
// block (zones may overlap, as overset grids do). Unstructured zones hold MIXED and
// single-type sections of TETRA_4, PYRA_5, PENTA_6 and HEXA_8 (node order mapped to VTK's,
// cgns_elements.h); point, edge and face sections (boundary patches) are skipped; structured
// zones become hexahedra. Steps come from BaseIterativeData (TimeValues, else IterationValues)
// and each zone's ZoneIterativeData: GridCoordinatesPointers (moving or deforming grids),
// FlowSolution*Pointers (FlowSolutionPointers, and any further FlowSolution...Pointers, e.g.
// one for the vertex and one for the cell-centred solution) and RigidGridMotionPointers. A
// file without BaseIterativeData is one step. Fields are the Vertex and CellCenter
// FlowSolution arrays; "<v>X/Y/Z" become the vector "<v>". A field named IBLANK (any case)
// is overset blanking: cells it marks 0 (cell-centred, or any node at 0 when vertex-centred)
// are removed, as hole cutting does, and the array stays on the kept cells.
//
// The mesh (elements and the coordinates of the reference grid) is read once and kept; a
// step reads only its solution, its motion and, if it names another grid, those coordinates.
// RigidGridMotion (OriginLocation, RigidRotationAngle about x, then y, then z, in radians
// unless DimensionalUnits say degrees) moves the zone's coordinates and is handed on as the
// block's DeclaredMotion.
//
// Every defect is Error(invalid_input) naming the file, the node path (/Base/Zone/Section) and
// what is wrong: NGON_n/NFACE_n and higher-order elements (unless skip_unsupported_cells
// drops them), missing nodes and solutions, counts that disagree. Sizes are checked before the
// library reads data into hv's buffers.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "import/vtk_series.h"
#include "mesh/hybrid_step.h"

namespace hv {

struct CgnsZoneInfo {
  std::string name;
  std::string path;  // "/Base/Zone"
  bool structured = false;
  std::array<int64_t, 3> vertex_dims{0, 0, 0};  // structured zones: points along i, j, k
  int64_t vertex_count = 0;
  int64_t cell_count = 0;  // volume elements, as the zone declares them
};

struct CgnsReaderState;  // the open file, each zone's step table and the kept mesh

struct CgnsSeries {
  std::string path;
  std::string base;           // the base's name
  std::vector<double> times;  // per step, increasing
  std::vector<CgnsZoneInfo> zones;
  std::shared_ptr<CgnsReaderState> state;
};

// Opens the file and reads its structure (no bulk data). Throws Error(invalid_input).
CgnsSeries open_cgns_series(const std::string& path);

// The fields of step `step` (all zones carry the same ones, or the file is refused).
std::vector<FieldInfo> list_cgns_fields(const CgnsSeries& series, size_t step = 0);

// Step `step` as a HybridStep (blocks only, no AMR): cells in VTK order, oriented by signed
// volume, blanked cells removed, arrays selected as in read_step. Safe to call from several
// threads (the library is used by one at a time). The result passed require_valid().
HybridStep read_cgns_step(const CgnsSeries& series, size_t step, const ImportOptions& options,
                          ImportStats* stats = nullptr);

// How often zones' elements and coordinates were read from the file so far (the mesh is
// read once per zone and kept; tests check that a series does not read it every step).
struct CgnsReadCounts {
  uint64_t mesh_reads = 0;
  uint64_t coordinate_reads = 0;
};
CgnsReadCounts cgns_read_counts(const CgnsSeries& series);

}  // namespace hv
