// A VTK XML time series (lib/import/vtk_series.cpp): the .pvd parser, the layout checks across
// steps, the fields from the markup, and the read of every step through VTK (blocks, .vtm
// multiblocks, .vthb AMR with its .vti patches), validated as hv-preprocess validates it. The
// input is several files (fuzz_common.h's "==> NAME <==" format), series.pvd among them. The
// outcome is the steps or Error(invalid_input) naming the file and the element.
#include <string>

#include "fuzz_common.h"
#include "import/vtk_series.h"

using namespace hv;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::init_harness("vtk_series");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string dir = fuzz::scratch_dir() + "/series";
  fuzz::write_files(dir, data, size);
  fuzz::expect_clean("vtk_series", [&] {
    const Series series = open_series(dir + "/series.pvd");
    (void)list_fields(series, 0);
    ImportOptions options;
    options.skip_unsupported_cells = true;
    for (size_t step = 0; step < series.steps.size() && step < 3; ++step)
      (void)read_step(series, step, options);
  });
  return 0;
}
