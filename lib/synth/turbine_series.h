// hv-synth's turbine case: sizes, the step generator and the series writer.
//  tiny  - unit tests and the demo: under 200K cells in all, a step in well under a second;
//  small - about 200K near-body cells, 6 AMR levels, several hundred patches;
//  large - the paper's Large: about 3.2M tetrahedra, 2.6M prisms, 29K pyramids (plus
//          hexahedra) near the body, 6 levels and thousands of patches off it.
// Everything is a function of (size, seed, seam mismatch, step): the same inputs give the same
// files.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "core/progress.h"
#include "mesh/hybrid_step.h"
#include "synth/amr_regrid.h"
#include "synth/rotor_mesh.h"
#include "synth/turbine_field.h"

namespace hv {

enum class SynthSize { tiny, small, large };
SynthSize parse_synth_size(const std::string& text);  // Error(usage) for an unknown name
const char* synth_size_name(SynthSize size);

struct TurbineCase {
  RotorMeshOptions mesh;
  RegridOptions amr;
  double time_step = 0;  // the rotor turns 4 degrees per step
};
TurbineCase turbine_case(SynthSize size);

// Builds the steps of one case: the near-body blocks once, then each step by rotating them,
// blanking, sampling the field and re-gridding the AMR.
class TurbineGenerator {
 public:
  TurbineGenerator(const TurbineCase& turbine, uint64_t seed, double seam_mismatch);

  double time_of(int step) const { return step * case_.time_step; }
  // Step `step` in memory, valid (require_valid); *blanked gets the cells removed. With
  // `holes`, no cell is removed and (*holes)[b][c] marks those of block b the tower cuts.
  HybridStep make_step(int step, uint64_t* blanked = nullptr,
                       std::vector<std::vector<uint8_t>>* holes = nullptr) const;

  const TurbineCase& turbine() const { return case_; }

 private:
  TurbineCase case_;
  TurbineField field_;
  std::vector<RotorBlock> blocks_;
};

// What hv-synth writes: VTK XML (series.pvd) or CGNS near-body steps with AMReX plotfiles.
enum class SynthFormat { vtk, cgns };

struct SynthOptions {
  std::string output_dir;
  SynthFormat format = SynthFormat::vtk;
  SynthSize size = SynthSize::tiny;
  int steps = 8;
  uint64_t seed = 1;
  double seam_mismatch = 0;
  bool force = false;  // write into a non-empty directory
  ProgressMode progress = ProgressMode::automatic;
};

struct SynthStepReport {
  int step = 0;
  double time = 0;
  uint64_t near_body_cells = 0;
  uint64_t blanked_cells = 0;
  uint64_t amr_patches = 0;
  uint64_t amr_cells = 0;
  int amr_levels = 0;
  uint64_t bytes = 0;
  double generate_seconds = 0;
  double write_seconds = 0;
};

struct SynthReport {
  std::string pvd_path;  // the .pvd (vtk), or the CGNS file (cgns)
  std::string command;   // how hv-preprocess reads what was written
  std::vector<SynthStepReport> steps;
  std::string table;  // what was written, for the terminal
};

// Writes DIR/series.pvd and every step's files, or (format cgns) DIR/near_body.cgns (one zone
// per block, the mesh once, per step a RigidGridMotion, the vertex FlowSolution and a
// cell-centred IBLANK marking the tower's hole cells) and DIR/plt<NNNNN> plotfiles of the AMR.
// A non-empty DIR needs `force` (Error(usage) otherwise). Each step goes to a staging
// directory first and is renamed into place; the .pvd (the CGNS file) is written last.
SynthReport write_turbine_series(const SynthOptions& options);

// The tables of a step: cells per type and block, patches and cells per level.
std::string describe_step(const HybridStep& step);

}  // namespace hv
