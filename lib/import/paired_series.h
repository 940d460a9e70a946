// What hv-preprocess reads when it is more than one VTK .pvd: a near-body series (a .pvd of
// .vtu/.vtm blocks, or a CGNS file) and, optionally, an off-body series of its own (AMReX
// plotfiles, or a .pvd of .vthb files), paired step by step:
//
//   hv-preprocess mesh.cgns -o run.hvs                          CGNS blocks, no AMR
//   hv-preprocess mesh.cgns --offbody 'plt*' -o run.hvs         ... with AMReX plotfiles
//   hv-preprocess mesh.cgns --offbody amr.pvd -o run.hvs        ... with a VTK AMR series
//   hv-preprocess near.pvd --offbody 'out/plt*' -o run.hvs      VTK blocks with plotfiles
//
// --offbody takes plotfile directories, a glob of them (quoted, so that hv expands it; an
// unquoted one the shell expands works the same), or one .pvd. The near-body series gives the
// steps; each takes the off-body step of the same time (within a millionth of the smallest
// step spacing), or the one at the same position with `pair = index`. A series.pvd alone goes
// through preprocess_series as before.
#pragma once

#include <string>
#include <vector>

#include "import/amrex_plotfile.h"
#include "import/cgns_read.h"
#include "import/vtk_series.h"
#include "import/vtk_source.h"

namespace hv {

enum class PairBy { time, index };

struct InputSpec {
  std::string near_body;              // a .pvd or a CGNS file (.cgns, .hdf, .adf)
  std::vector<std::string> off_body;  // plotfile directories, globs of them, or one .pvd
  PairBy pair = PairBy::time;
};

// True for a file name hv reads as CGNS.
bool is_cgns_path(const std::string& path);

struct PairedSeries {
  std::string name;  // for messages and the manifest: "mesh.cgns + plt00000..plt00030"
  bool near_is_cgns = false;
  Series vtk_near;
  CgnsSeries cgns_near;
  enum class OffBody { none, plotfiles, vtk } off_kind = OffBody::none;
  std::vector<PlotfileInfo> plotfiles;  // by increasing time
  Series vtk_off;
  std::vector<double> times;         // per step (the near-body series' times)
  std::vector<int64_t> off_step;     // per step, the off-body step paired with it
  std::vector<std::string> sources;  // every file or directory read, absolute
};

// Opens both series and pairs them. Error(invalid_input) naming the files for what does not
// fit (no plotfile matches a glob, a .pvd that holds AMR and --offbody too, unpaired times),
// Error(usage) for a bad combination.
PairedSeries open_paired_series(const InputSpec& spec);

// The fields of both parts (a field in both is listed once per association, with both flags).
std::vector<FieldInfo> list_paired_fields(const PairedSeries& series);

HybridStep read_paired_step(const PairedSeries& series, size_t step, const ImportOptions& options,
                            ImportStats* stats = nullptr);

// preprocess_series for a paired input: the same store, steps, variables and failure handling.
PreprocessReport preprocess_paired(const InputSpec& spec, const PreprocessOptions& options);

}  // namespace hv
