// Internals of the VTK import (lib/import only): one near-body .vtu or one AMR .vthb into the
// HybridStep model, each file checked by the XML scanner before VTK reads it, and everything
// VTK returns validated against the file it came from.
#pragma once

#include <set>
#include <string>
#include <vector>

#include "import/vtk_series.h"
#include "import/vtk_xml_scan.h"
#include "mesh/hybrid_step.h"

namespace hv {

// Which source arrays to load; `all` when the caller asked for every array.
struct ArrayWanted {
  bool all = true;
  std::set<std::string> names;
  bool wants(const std::string& name) const { return all || names.count(name) > 0; }
};

// Per-file counters merged into ImportStats by the caller.
struct FileCounters {
  uint64_t flipped_cells = 0;
  uint64_t skipped_cells = 0;
  uint64_t blanked_cells = 0;  // overset holes removed (IBLANK 0, vtkGhostType hidden)
};

// Reads one .vtu as a block named `name`: cells of unsupported type rejected (named by type and
// count) or dropped, orientation fixed by signed volume, the block validated with the file name
// in every message.
NearBodyBlock read_vtu_block(const std::string& path, const std::string& name,
                             const ArrayWanted& wanted, bool skip_unsupported,
                             FileCounters& counters);

// The leaves of a .vtm, in document order: (file, name) with paths resolved.
struct VtmLeaf {
  std::string file;
  std::string name;
  int line = 0;
};
std::vector<VtmLeaf> vtm_leaves(const std::string& path, const std::string& part_name);

// The patches of a .vthb: level, index box and file, with origin and per-level spacing.
struct VthbPatch {
  int32_t level = 0;
  IndexBox box;
  std::string file;
  int line = 0;
};
struct VthbLayout {
  Vec3d origin;
  std::vector<Vec3d> level_spacing;
  std::vector<VthbPatch> patches;
};
VthbLayout vthb_layout(const std::string& path);

// Reads the whole hierarchy: every patch's .vti through VTK, checked against its box.
AmrHierarchy read_vthb(const std::string& path, const ArrayWanted& wanted);

// Array names, associations and components a data file declares (from its markup).
struct ArraySignature {
  std::string name;
  Association association = Association::point;
  int components = 1;
  auto operator<=>(const ArraySignature&) const = default;
};
std::vector<ArraySignature> declared_arrays(const VtkXmlFile& file);

// Throws Error(invalid_input) "<file>: <message>" for what VTK reported while reading.
void throw_if_vtk_failed(const std::string& path, const std::string& what);
// Clears what VTK reported on this thread so far.
void clear_vtk_messages();

}  // namespace hv
