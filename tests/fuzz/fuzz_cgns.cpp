// A CGNS file (lib/import/cgns_*.cpp): hv's checks before the CGNS library (and HDF5 under
// it) opens the file, the node-tree scan, the series structure, the fields, and the read of
// the first steps. The outcome is the steps or Error(invalid_input) naming the file and the
// node. What the libraries themselves do with a file that passes hv's checks is reported by
// the sanitizers as hv's finding too: hv hands them the file.
#include <string>

#include "fuzz_common.h"
#include "import/cgns_read.h"

using namespace hv;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::init_harness("cgns");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fuzz::scratch_dir() + "/input.cgns";
  fuzz::write_file(path, data, size);
  fuzz::expect_clean("cgns", [&] {
    const CgnsSeries series = open_cgns_series(path);
    (void)list_cgns_fields(series, 0);
    ImportOptions options;
    options.skip_unsupported_cells = true;
    for (size_t step = 0; step < series.times.size() && step < 2; ++step)
      (void)read_cgns_step(series, step, options);
  });
  return 0;
}
