// open_cgns_series: the structure of a CGNS file (base, zones, solutions, grids, motions and
// which of them each step uses), read and checked before any bulk data.
#include <cgnslib.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "import/cgns_state.h"
#include "import/field_tools.h"

namespace hv {

std::string cgns_name(const char* text, size_t size) {
  size_t end = 0;
  while (end < size && text[end] != '\0') ++end;
  while (end > 0 && text[end - 1] == ' ') --end;
  return std::string(text, end);
}

namespace {

// The DataArray children of the node cg_goto went to: name -> (A, type, dims).
struct ArrayEntry {
  int index = 0;
  CGNS_ENUMT(DataType_t) type = CGNS_ENUMV(DataTypeNull);
  std::vector<int64_t> dims;
};
std::map<std::string, ArrayEntry> arrays_here(const std::string& file, const std::string& node) {
  int count = 0;
  if (cg_narrays(&count) != CG_OK) cgns_library_fail(file, node, "cannot list the data arrays");
  std::map<std::string, ArrayEntry> out;
  for (int a = 1; a <= count; ++a) {
    char name[33] = {};
    ArrayEntry entry;
    entry.index = a;
    int rank = 0;
    cgsize_t dims[12] = {};
    if (cg_array_info(a, name, &entry.type, &rank, dims) != CG_OK)
      cgns_library_fail(file, node, fmt::format("cannot read data array {}", a));
    if (rank < 0 || rank > 12)
      cgns_fail(file, node, fmt::format("array '{}' has rank {}", name, rank));
    for (int d = 0; d < rank; ++d) entry.dims.push_back(dims[d]);
    out[cgns_name(name, 32)] = entry;
  }
  return out;
}

int64_t element_count(const std::vector<int64_t>& dims) {
  int64_t n = dims.empty() ? 0 : 1;
  for (int64_t d : dims) n *= d;
  return n;
}

std::vector<double> read_real_array(const std::string& file, const std::string& node,
                                    const ArrayEntry& entry, int64_t expected) {
  if (element_count(entry.dims) != expected || entry.dims.size() != 1)
    cgns_fail(
        file, node,
        fmt::format("holds {} values where {} are needed", element_count(entry.dims), expected));
  std::vector<double> values(static_cast<size_t>(expected));
  if (expected > 0 && cg_array_read_as(entry.index, CGNS_ENUMV(RealDouble), values.data()) != CG_OK)
    cgns_library_fail(file, node, "cannot read the values");
  return values;
}

// A [32, steps] character array of node names.
std::vector<std::string> read_pointers(const std::string& file, const std::string& node,
                                       const ArrayEntry& entry, int64_t steps) {
  if (entry.type != CGNS_ENUMV(Character) || entry.dims.size() != 2 || entry.dims[0] != 32 ||
      entry.dims[1] != steps)
    cgns_fail(file, node,
              fmt::format("is not a [32, {}] character array (one node name per step of "
                          "BaseIterativeData): it has {} dimensions [{}]",
                          steps, entry.dims.size(), fmt::join(entry.dims, ", ")));
  std::vector<char> text(static_cast<size_t>(32 * steps));
  if (cg_array_read(entry.index, text.data()) != CG_OK)
    cgns_library_fail(file, node, "cannot read the node names");
  std::vector<std::string> names;
  for (int64_t s = 0; s < steps; ++s) names.push_back(cgns_name(text.data() + 32 * s, 32));
  return names;
}

bool is_null_pointer(const std::string& name) {
  return name.empty() || name == "Null" || name == "null";
}

void read_zone_structure(CgnsReaderState& state, CgnsZoneState& zone, int64_t steps) {
  const int fn = state.fn();
  const std::string& file = state.path;
  const int B = state.base, Z = zone.zone;
  const std::string& zpath = zone.info.path;

  int grid_count = 0;
  if (cg_ngrids(fn, B, Z, &grid_count) != CG_OK)
    cgns_library_fail(file, zpath, "cannot list the GridCoordinates nodes");
  for (int g = 1; g <= grid_count; ++g) {
    char name[33] = {};
    if (cg_grid_read(fn, B, Z, g, name) != CG_OK)
      cgns_library_fail(file, zpath, fmt::format("cannot read GridCoordinates node {}", g));
    zone.grids.push_back(cgns_name(name, 32));
  }
  if (zone.grids.empty())
    cgns_fail(file, zpath + "/GridCoordinates", "missing: the zone has no coordinates");

  int solution_count = 0;
  if (cg_nsols(fn, B, Z, &solution_count) != CG_OK)
    cgns_library_fail(file, zpath, "cannot list the FlowSolution nodes");
  for (int s = 1; s <= solution_count; ++s) {
    CgnsSolution solution;
    solution.index = s;
    char name[33] = {};
    CGNS_ENUMT(GridLocation_t) location = CGNS_ENUMV(Vertex);
    if (cg_sol_info(fn, B, Z, s, name, &location) != CG_OK)
      cgns_library_fail(file, zpath, fmt::format("cannot read FlowSolution node {}", s));
    solution.name = cgns_name(name, 32);
    solution.location_name = cg_GridLocationName(location);
    solution.location = location == CGNS_ENUMV(Vertex)       ? CgnsLocation::vertex
                        : location == CGNS_ENUMV(CellCenter) ? CgnsLocation::cell
                                                             : CgnsLocation::other;
    CGNS_ENUMT(PointSetType_t) set_type = CGNS_ENUMV(PointSetTypeNull);
    cgsize_t set_size = 0;
    if (cg_sol_ptset_info(fn, B, Z, s, &set_type, &set_size) == CG_OK &&
        set_type != CGNS_ENUMV(PointSetTypeNull))
      solution.point_set = true;
    int field_count = 0;
    const std::string spath = zpath + "/" + solution.name;
    if (cg_nfields(fn, B, Z, s, &field_count) != CG_OK)
      cgns_library_fail(file, spath, "cannot list the fields");
    for (int f = 1; f <= field_count; ++f) {
      CgnsField field;
      field.index = f;
      char field_name[33] = {};
      CGNS_ENUMT(DataType_t) type = CGNS_ENUMV(DataTypeNull);
      if (cg_field_info(fn, B, Z, s, f, &type, field_name) != CG_OK)
        cgns_library_fail(file, spath, fmt::format("cannot read field {}", f));
      field.name = cgns_name(field_name, 32);
      field.data_type = static_cast<int>(type);
      if (type == CGNS_ENUMV(Character)) continue;  // text carries no field
      solution.fields.push_back(field);
    }
    zone.solutions.push_back(std::move(solution));
  }

  int motion_count = 0;
  if (cg_n_rigid_motions(fn, B, Z, &motion_count) != CG_OK)
    cgns_library_fail(file, zpath, "cannot list the RigidGridMotion nodes");
  for (int r = 1; r <= motion_count; ++r) {
    char name[33] = {};
    CGNS_ENUMT(RigidGridMotionType_t) type = CGNS_ENUMV(RigidGridMotionTypeNull);
    if (cg_rigid_motion_read(fn, B, Z, r, name, &type) != CG_OK)
      cgns_library_fail(file, zpath, fmt::format("cannot read RigidGridMotion node {}", r));
    zone.motions.push_back(cgns_name(name, 32));
  }

  // Which grid, solutions and motion each step uses.
  auto find = [](const std::vector<std::string>& names, const std::string& name) {
    const auto it = std::find(names.begin(), names.end(), name);
    return it == names.end() ? -1 : static_cast<int>(it - names.begin());
  };
  const int reference_grid = std::max(find(zone.grids, "GridCoordinates"), 0);
  zone.steps.assign(static_cast<size_t>(steps), CgnsZoneStep{reference_grid, {}, -1, ""});
  char iter_name[33] = {};
  const int has_iterative = cg_ziter_read(fn, B, Z, iter_name);
  if (has_iterative != CG_OK && has_iterative != CG_NODE_NOT_FOUND)
    cgns_library_fail(file, zpath, "cannot read ZoneIterativeData");
  bool solution_pointers = false, motion_pointers = false;
  if (has_iterative == CG_OK) {
    const std::string ipath = zpath + "/" + cgns_name(iter_name, 32);
    if (cg_goto(fn, B, "Zone_t", Z, "ZoneIterativeData_t", 1, "end") != CG_OK)
      cgns_library_fail(file, ipath, "cannot open ZoneIterativeData");
    for (const auto& [name, entry] : arrays_here(file, ipath)) {
      const std::string node = ipath + "/" + name;
      const bool grid_pointers = name == "GridCoordinatesPointers";
      const bool motion = name == "RigidGridMotionPointers";
      const bool solution = name.rfind("FlowSolution", 0) == 0 && name.size() >= 20 &&
                            name.compare(name.size() - 8, 8, "Pointers") == 0;
      if (!grid_pointers && !motion && !solution) continue;
      const std::vector<std::string> names = read_pointers(file, node, entry, steps);
      for (int64_t s = 0; s < steps; ++s) {
        const std::string& target = names[static_cast<size_t>(s)];
        CgnsZoneStep& step = zone.steps[static_cast<size_t>(s)];
        if (is_null_pointer(target)) continue;
        const std::string at = fmt::format("{}[{}] names '{}'", node, s, target);
        if (grid_pointers) {
          step.grid = find(zone.grids, target);
          if (step.grid < 0)
            cgns_fail(file, node,
                      fmt::format("entry {} names GridCoordinates '{}', which zone '{}' "
                                  "does not have (missing node)",
                                  s, target, zone.info.name));
        } else if (motion) {
          step.motion = find(zone.motions, target);
          if (step.motion < 0)
            cgns_fail(file, node,
                      fmt::format("entry {} names RigidGridMotion '{}', which zone '{}' "
                                  "does not have (missing node)",
                                  s, target, zone.info.name));
        } else {
          int index = -1;
          for (size_t k = 0; k < zone.solutions.size(); ++k)
            if (zone.solutions[k].name == target) index = static_cast<int>(k);
          if (index < 0)
            cgns_fail(file, node,
                      fmt::format("entry {} names FlowSolution '{}', which zone '{}' does "
                                  "not have (missing solution)",
                                  s, target, zone.info.name));
          step.solutions.push_back(index);
        }
        step.where = at;
      }
      solution_pointers = solution_pointers || solution;
      motion_pointers = motion_pointers || motion;
    }
  }
  // Without pointers a one-step file uses everything there is; a longer series must say
  // which node belongs to which step.
  if (!solution_pointers && !zone.solutions.empty()) {
    if (steps > 1)
      cgns_fail(file, zpath,
                fmt::format("{} FlowSolution nodes but no ZoneIterativeData/FlowSolutionPointers "
                            "to say which of the {} steps each belongs to",
                            zone.solutions.size(), steps));
    for (size_t k = 0; k < zone.solutions.size(); ++k)
      zone.steps[0].solutions.push_back(static_cast<int>(k));
  }
  if (!motion_pointers && !zone.motions.empty()) {
    if (steps > 1 || zone.motions.size() > 1)
      cgns_fail(file, zpath,
                fmt::format("{} RigidGridMotion nodes but no ZoneIterativeData/"
                            "RigidGridMotionPointers to say which of the {} steps each belongs to",
                            zone.motions.size(), steps));
    zone.steps[0].motion = 0;
  }
}

}  // namespace

CgnsSeries open_cgns_series(const std::string& path) {
  auto lock = cgns_lock();
  auto state = std::make_shared<CgnsReaderState>();
  state->path = path;
  state->file = std::make_unique<CgnsFile>(path, CgnsFile::Mode::read);
  const int fn = state->fn();

  int base_count = 0;
  if (cg_nbases(fn, &base_count) != CG_OK) cgns_library_fail(path, "/", "cannot list the bases");
  CgnsSeries series;
  series.path = path;
  std::vector<std::string> seen;
  for (int b = 1; b <= base_count && series.base.empty(); ++b) {
    char name[33] = {};
    int cell_dim = 0, phys_dim = 0;
    if (cg_base_read(fn, b, name, &cell_dim, &phys_dim) != CG_OK)
      cgns_library_fail(path, "/", fmt::format("cannot read base {}", b));
    seen.push_back(
        fmt::format("'{}' ({}-D cells in {}-D)", cgns_name(name, 32), cell_dim, phys_dim));
    if (cell_dim == 3 && phys_dim == 3) {
      series.base = cgns_name(name, 32);
      state->base = b;
    }
  }
  if (series.base.empty())
    cgns_fail(path, "/",
              fmt::format("no base of 3-D cells in 3-D space (CellDimension 3); the file has {}",
                          seen.empty() ? std::string("no base")
                                       : fmt::format("{}", fmt::join(seen, ", "))));
  if (base_count > 1) spdlog::info("{}: reading base '{}' of {}", path, series.base, base_count);
  const int B = state->base;
  state->base_path = "/" + series.base;

  // Steps and their times.
  char iter_name[33] = {};
  int steps = 0;
  const int has_iterative = cg_biter_read(fn, B, iter_name, &steps);
  if (has_iterative == CG_NODE_NOT_FOUND) {
    series.times = {0.0};
  } else if (has_iterative != CG_OK) {
    cgns_library_fail(path, state->base_path, "cannot read BaseIterativeData");
  } else {
    const std::string ipath = state->base_path + "/" + cgns_name(iter_name, 32);
    if (steps < 1) cgns_fail(path, ipath, fmt::format("NumberOfSteps is {}", steps));
    if (cg_goto(fn, B, "BaseIterativeData_t", 1, "end") != CG_OK)
      cgns_library_fail(path, ipath, "cannot open BaseIterativeData");
    const auto arrays = arrays_here(path, ipath);
    if (const auto it = arrays.find("TimeValues"); it != arrays.end()) {
      series.times = read_real_array(path, ipath + "/TimeValues", it->second, steps);
    } else if (const auto iv = arrays.find("IterationValues"); iv != arrays.end()) {
      series.times = read_real_array(path, ipath + "/IterationValues", iv->second, steps);
    } else {
      cgns_fail(path, ipath, "has neither TimeValues nor IterationValues (missing node)");
    }
    for (size_t s = 0; s < series.times.size(); ++s)
      if (!std::isfinite(series.times[s]) || (s > 0 && !(series.times[s] > series.times[s - 1])))
        cgns_fail(path, ipath,
                  fmt::format("time {} of step {} is not finite and after step {}'s",
                              series.times[s], s, s == 0 ? 0 : s - 1));
  }

  int zone_count = 0;
  if (cg_nzones(fn, B, &zone_count) != CG_OK)
    cgns_library_fail(path, state->base_path, "cannot list the zones");
  if (zone_count < 1) cgns_fail(path, state->base_path, "the base holds no zone");
  for (int z = 1; z <= zone_count; ++z) {
    CgnsZoneState zone;
    zone.zone = z;
    char name[33] = {};
    cgsize_t size[9] = {};
    CGNS_ENUMT(ZoneType_t) type = CGNS_ENUMV(ZoneTypeNull);
    if (cg_zone_type(fn, B, z, &type) != CG_OK || cg_zone_read(fn, B, z, name, size) != CG_OK)
      cgns_library_fail(path, state->base_path, fmt::format("cannot read zone {}", z));
    zone.info.name = cgns_name(name, 32);
    zone.info.path = state->base_path + "/" + zone.info.name;
    if (type == CGNS_ENUMV(Structured)) {
      int index_dim = 0;
      if (cg_index_dim(fn, B, z, &index_dim) != CG_OK || index_dim != 3)
        cgns_fail(
            path, zone.info.path,
            fmt::format("a structured zone of index dimension {} (hv reads 3-D zones)", index_dim));
      zone.info.structured = true;
      for (int a = 0; a < 3; ++a) {
        zone.info.vertex_dims[a] = size[a];
        if (size[a] < 2 || size[3 + a] != size[a] - 1)
          cgns_fail(path, zone.info.path,
                    fmt::format("structured zone size {}x{}x{} vertices, {}x{}x{} cells: counts "
                                "disagree or the zone is flat",
                                size[0], size[1], size[2], size[3], size[4], size[5]));
      }
      zone.info.vertex_count = int64_t(size[0]) * size[1] * size[2];
      zone.info.cell_count = int64_t(size[3]) * size[4] * size[5];
    } else if (type == CGNS_ENUMV(Unstructured)) {
      zone.info.vertex_count = size[0];
      zone.info.cell_count = size[1];
      if (size[0] < 4 || size[1] < 1)
        cgns_fail(path, zone.info.path,
                  fmt::format("zone of {} vertices and {} cells (empty)", size[0], size[1]));
    } else {
      cgns_fail(path, zone.info.path, "zone type is neither Structured nor Unstructured");
    }
    if (zone.info.vertex_count > INT32_MAX)
      cgns_fail(
          path, zone.info.path,
          fmt::format("{} vertices exceed hv's 32-bit vertex indices", zone.info.vertex_count));
    read_zone_structure(*state, zone, static_cast<int64_t>(series.times.size()));
    series.zones.push_back(zone.info);
    state->zones.push_back(std::move(zone));
  }
  series.state = state;
  return series;
}

}  // namespace hv
