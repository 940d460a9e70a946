// Writing hv-synth's output through VTK's own XML writers, so that ParaView opens it: one
// .vtu per near-body block and one .vthb (vtkOverlappingAMR) with its .vti patches per step,
// and the .pvd collection that lists them. Files are written under a staging directory and
// renamed into place; the .pvd last.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "mesh/hybrid_step.h"

namespace hv {

// Writes `block` to `path` (raw appended binary, LZ4; float64 points, float32 arrays).
// Returns the bytes written.
uint64_t write_block_vtu(const NearBodyBlock& block, const std::string& path);

// Writes `amr` to `path` (a .vthb) and its patches to the directory named after the file's
// stem beside it, as vtkXMLUniformGridAMRWriter lays them out. Returns the bytes written.
uint64_t write_amr_vthb(const AmrHierarchy& amr, const std::string& path);

struct PvdDataSet {
  double time = 0;
  int part = 0;
  std::string file;  // relative to the .pvd
  std::string name;  // the block's name ("" for none)
};

// Writes the collection to `path` through a temporary name.
void write_pvd(const std::string& path, const std::vector<PvdDataSet>& entries);

}  // namespace hv
