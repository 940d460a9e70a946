// hv-synth's CGNS output: a near-body series in one CGNS file, written through the CGNS
// library as a moving-body solver writes it. One Unstructured zone per block with its
// reference coordinates and all its cells in one MIXED section (ElementStartOffset), written
// once; per step a RigidGridMotion (rotation angles about x, y, z in radians, origin fixed), a
// Vertex FlowSolution of the point arrays and a CellCenter one of the cell arrays and the
// blanking (IBLANK 0 on hole cells); at the end BaseIterativeData (TimeValues) and per zone
// ZoneIterativeData with RigidGridMotionPointers, FlowSolutionPointers (vertex) and
// FlowSolutionCellPointers (cell). Vectors are written as <v>X, <v>Y, <v>Z.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "mesh/hybrid_step.h"

namespace hv {

class CgnsFile;

class CgnsSeriesWriter {
 public:
  // `blocks`: each block's reference points and every cell (VTK order); arrays are ignored.
  CgnsSeriesWriter(const std::string& path, const std::vector<NearBodyBlock>& blocks);
  ~CgnsSeriesWriter();

  struct BlockStep {
    std::array<double, 3> angles{0, 0, 0};           // rotation of the reference coordinates
    const std::vector<DataArray>* arrays = nullptr;  // point arrays and cell arrays (all cells)
    const std::vector<uint8_t>* holes = nullptr;     // per cell, 1 where blanked
  };
  void add_step(double time, const std::vector<BlockStep>& blocks);

  // Writes the iterative data and closes the file; returns its size in bytes.
  uint64_t finish();

 private:
  std::string path_;
  std::unique_ptr<CgnsFile> file_;
  std::vector<std::string> zone_names_;
  std::vector<uint64_t> cell_counts_;
  std::vector<double> times_;
  bool any_cell_solution_ = false;
};

}  // namespace hv
