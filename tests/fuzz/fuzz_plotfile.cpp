// An AMReX plotfile (lib/import/amrex_plotfile.cpp): the Header, each level's Cell_H and the
// FAB files, checked against each other and read into a hierarchy that is validated as a
// HybridStep's AMR part. The input is the plotfile's files (fuzz_common.h's "==> NAME <=="
// format: Header, Level_0/Cell_H, Level_0/Cell_D_00000, ...). The outcome is the hierarchy or
// Error(invalid_input) naming the file and the line or box.
#include <string>

#include "fuzz_common.h"
#include "import/amrex_plotfile.h"

using namespace hv;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::init_harness("plotfile");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string dir = fuzz::scratch_dir() + "/plt00000";
  fuzz::write_files(dir, data, size);
  fuzz::expect_clean("plotfile", [&] {
    const PlotfileInfo info = read_plotfile_header(dir);
    (void)plotfile_fields(info);
    (void)read_plotfile(info, {}, {});
  });
  return 0;
}
