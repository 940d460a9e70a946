// What hv checks of a CGNS file before the CGNS library (and HDF5 under it) opens it: that it
// exists, is a regular, non-empty file, starts like an HDF5 or ADF database, and, for HDF5, is
// as long as its superblock says (a truncated copy would otherwise reach the library, whose
// message is a bare "File-open error"). Throws Error(invalid_input) naming the file.
#pragma once

#include <string>

namespace hv {

void check_cgns_file(const std::string& path);

}  // namespace hv
