// One VTK XML file (lib/import/vtk_xml_scan.cpp, vtk_read.cpp): the markup scan, the check of
// every declared size against the data (which must keep VTK from reading a file it would
// abort on), the declared arrays, and, for an unstructured grid, VTK's own read of the block
// with everything it returns validated. The outcome is a block or Error(invalid_input) naming
// the file.
#include <string>

#include "fuzz_common.h"
#include "import/vtk_read.h"
#include "import/vtk_xml_scan.h"

using namespace hv;

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  fuzz::init_harness("vtk_xml");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = fuzz::scratch_dir() + "/input.vtu";
  fuzz::write_file(path, data, size);
  fuzz::expect_clean("vtk_xml", [&] {
    const VtkXmlFile file = scan_vtk_xml(path, "", "fuzz input");
    check_vtk_xml_sizes(file);
    (void)declared_arrays(file);
    if (file.type == "UnstructuredGrid") {
      clear_vtk_messages();
      FileCounters counters;
      (void)read_vtu_block(path, "block", ArrayWanted{}, /*skip_unsupported=*/true, counters);
    } else if (file.type == "vtkMultiBlockDataSet") {
      (void)vtm_leaves(path, "part");
    } else if (file.type == "vtkOverlappingAMR") {
      (void)vthb_layout(path);
    }
  });
  return 0;
}
