// What hv checks of a CGNS file before the CGNS library (and HDF5 under it) opens it: that it
// exists, is a regular, non-empty file, starts like an HDF5 or ADF database, and, for HDF5, is
// as long as its superblock says (a truncated copy would otherwise reach the library, whose
// message is a bare "File-open error"). Throws Error(invalid_input) naming the file.
#pragma once

#include <string>

namespace hv {

void check_cgns_file(const std::string& path);

// A walk over the node tree (the library's node-level interface, which reads node headers
// only) for what would make the library's own open fail with a message that names no node:
// BaseIterativeData arrays whose length is not NumberOfSteps, solutions at a GridLocation hv
// does not read. Throws Error(invalid_input) naming the file and the node path.
void scan_cgns_tree(const std::string& path);

}  // namespace hv
