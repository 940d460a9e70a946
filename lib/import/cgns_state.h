// Internals of the CGNS reader (lib/import only): what open_cgns_series learns of the file's
// structure, the per-zone step table, and the mesh kept between steps. Every function here
// expects the caller to hold cgns_lock().
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "import/cgns_library.h"
#include "import/cgns_read.h"

namespace hv {

enum class CgnsLocation : uint8_t { vertex, cell, other };

struct CgnsField {
  std::string name;
  int index = 0;      // F (1-based)
  int data_type = 0;  // CGNS DataType_t
};

struct CgnsSolution {
  std::string name;
  int index = 0;  // S (1-based)
  CgnsLocation location = CgnsLocation::vertex;
  std::string location_name;  // as the file says ("Vertex", "FaceCenter", ...)
  bool point_set = false;     // defined on a PointList/PointRange (not read)
  std::vector<CgnsField> fields;
};

// What a zone uses at one step.
struct CgnsZoneStep {
  int grid = 0;                // index into CgnsZoneState::grids
  std::vector<int> solutions;  // indices into CgnsZoneState::solutions
  int motion = -1;             // index into CgnsZoneState::motions, -1 for none
  std::string where;           // the pointer that chose them, for messages
};

// The mesh of a zone as read once: cells in VTK order (no points), and for each cell its
// position among the zone's volume elements (the index of its cell-centred values).
struct CgnsMesh {
  bool read = false;
  bool skip_unsupported = false;  // the option it was read with
  NearBodyBlock cells;
  std::vector<int64_t> volume_index;
  uint64_t skipped = 0;
};

struct CgnsZoneState {
  CgnsZoneInfo info;
  int zone = 0;                    // Z (1-based)
  std::vector<std::string> grids;  // GridCoordinates_t nodes, G = index + 1
  std::vector<CgnsSolution> solutions;
  std::vector<std::string> motions;  // RigidGridMotion_t nodes, R = index + 1
  std::vector<CgnsZoneStep> steps;
  CgnsMesh mesh;
  int points_grid = -1;  // the grid whose coordinates `points` holds
  std::vector<Vec3d> points;
};

struct CgnsReaderState {
  std::unique_ptr<CgnsFile> file;
  std::string path;
  int base = 1;
  std::string base_path;  // "/Base"
  std::vector<CgnsZoneState> zones;
  CgnsReadCounts counts;

  int fn() const { return file->handle(); }
};

// Dimensions of the node at `path` (absolute, "/Base/Zone/Section/ElementStartOffset") as the
// file stores them, or nothing when there is no such node.
std::optional<std::vector<int64_t>> cgns_node_dims(const CgnsReaderState& state,
                                                   const std::string& path);

// Reads the zone's cells once (kept in zone.mesh); Error(invalid_input) for what hv cannot use.
void read_cgns_mesh(CgnsReaderState& state, CgnsZoneState& zone, bool skip_unsupported);

// The coordinates of grid `grid` of the zone (kept while the next step uses the same grid).
const std::vector<Vec3d>& read_cgns_points(CgnsReaderState& state, CgnsZoneState& zone, int grid);

// The rigid motion `motion` of the zone at `time` (the step's time, for rate-only motions).
DeclaredMotion read_cgns_motion(const CgnsReaderState& state, const CgnsZoneState& zone, int motion,
                                double time);

// Name from a fixed-width CGNS character field: up to `size` bytes, trailing blanks and NULs
// dropped.
std::string cgns_name(const char* text, size_t size);

}  // namespace hv
