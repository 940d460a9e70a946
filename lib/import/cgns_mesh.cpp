// The mesh of a CGNS zone: element sections (or the structured block) into VTK-ordered cells,
// the coordinates of a grid, and a zone's rigid motion. Sizes are checked against the file's
// node dimensions before the library copies data into hv's buffers: it reads whole nodes, so a
// node larger than its ElementRange says would otherwise overrun them.
#include <cgns_io.h>
#include <cgnslib.h>

#include <algorithm>
#include <cmath>
#include <map>

#include <spdlog/spdlog.h>

#include "core/error.h"
#include "import/cgns_elements.h"
#include "import/cgns_state.h"

namespace hv {

std::optional<std::vector<int64_t>> cgns_node_dims(const CgnsReaderState& state,
                                                   const std::string& path) {
  int cgio = 0;
  double root = 0, id = 0;
  if (cg_get_cgio(state.fn(), &cgio) != CG_OK || cg_root_id(state.fn(), &root) != CG_OK)
    cgns_library_fail(state.path, path, "cannot reach the file's node tree");
  if (cgio_get_node_id(cgio, root, path.c_str(), &id) != CG_OK) return std::nullopt;
  int rank = 0;
  cgsize_t dims[CGIO_MAX_DIMENSIONS] = {};
  if (cgio_get_dimensions(cgio, id, &rank, dims) != CG_OK || rank < 0 || rank > CGIO_MAX_DIMENSIONS)
    cgns_library_fail(state.path, path, "cannot read the node's dimensions");
  return std::vector<int64_t>(dims, dims + rank);
}

namespace {

int64_t product(const std::vector<int64_t>& dims) {
  int64_t n = dims.empty() ? 0 : 1;
  for (int64_t d : dims) n *= d;
  return n;
}

struct Section {
  int index = 0;
  std::string name;
  int type = 0;
  int64_t start = 0, end = 0;
};

// Unsupported elements found, by type, with the first section holding them.
struct Unsupported {
  uint64_t count = 0;
  std::string section;
  CgnsElementKind kind = CgnsElementKind::unknown;
};

void read_sections(const CgnsReaderState& state, CgnsZoneState& zone, bool skip_unsupported) {
  const int fn = state.fn();
  const std::string& file = state.path;
  const int B = state.base, Z = zone.zone;
  CgnsMesh& mesh = zone.mesh;
  int section_count = 0;
  if (cg_nsections(fn, B, Z, &section_count) != CG_OK)
    cgns_library_fail(file, zone.info.path, "cannot list the element sections");
  std::vector<Section> sections;
  for (int s = 1; s <= section_count; ++s) {
    Section section;
    section.index = s;
    char name[33] = {};
    CGNS_ENUMT(ElementType_t) type = CGNS_ENUMV(ElementTypeNull);
    cgsize_t start = 0, end = 0;
    int boundary = 0, parent = 0;
    if (cg_section_read(fn, B, Z, s, name, &type, &start, &end, &boundary, &parent) != CG_OK)
      cgns_library_fail(file, zone.info.path, fmt::format("cannot read element section {}", s));
    section.name = cgns_name(name, 32);
    section.type = static_cast<int>(type);
    section.start = start;
    section.end = end;
    const std::string node = zone.info.path + "/" + section.name;
    if (start < 1 || end < start)
      cgns_fail(file, node + "/ElementRange",
                fmt::format("ElementRange {}..{} is empty or reversed", start, end));
    sections.push_back(section);
  }
  if (sections.empty())
    cgns_fail(file, zone.info.path, "missing: the unstructured zone has no Elements_t section");
  // Cell-centred values follow the volume elements in element-number order.
  std::sort(sections.begin(), sections.end(),
            [](const Section& a, const Section& b) { return a.start < b.start; });

  std::map<int, Unsupported> unsupported;
  int64_t volume_elements = 0;
  const int64_t vertex_count = zone.info.vertex_count;
  auto add_element = [&](int type, const cgsize_t* nodes, const std::string& node,
                         int64_t element) {
    const CgnsElementInfo info = cgns_element_info(type);
    if (info.kind == CgnsElementKind::lower) return;  // boundary faces, edges, points
    const int64_t volume = volume_elements++;
    if (info.kind != CgnsElementKind::cell) {
      Unsupported& u = unsupported[type];
      if (u.count++ == 0) u.section = node;
      u.kind = info.kind;
      return;
    }
    int32_t ids[8];
    const int* order = cgns_to_vtk_order(*info.cell);
    for (int k = 0; k < info.node_count; ++k) {
      const int64_t id = nodes[order[k]];
      if (id < 1 || id > vertex_count)
        cgns_fail(
            file, node + "/ElementConnectivity",
            fmt::format("element {} names vertex {}, outside 1..{}", element, id, vertex_count));
      ids[k] = static_cast<int32_t>(id - 1);
    }
    mesh.cells.add_cell(static_cast<uint8_t>(*info.cell), ids, info.node_count);
    mesh.volume_index.push_back(volume);
  };

  for (const Section& section : sections) {
    const std::string node = zone.info.path + "/" + section.name;
    const CgnsElementInfo info = cgns_element_info(section.type);
    const int64_t count = section.end - section.start + 1;
    if (info.kind == CgnsElementKind::unknown)
      cgns_fail(file, node, fmt::format("element type {} is not one hv knows", section.type));
    if (info.kind == CgnsElementKind::lower) {
      spdlog::debug("{}: {}: skipping {} {} elements (not cells)", file, node, count, info.name);
      continue;
    }
    if (info.kind == CgnsElementKind::polyhedral && !skip_unsupported)
      cgns_fail(file, node,
                fmt::format("{} sections (polyhedra) are not supported; hv reads TETRA_4, PYRA_5, "
                            "PENTA_6, HEXA_8 and MIXED sections of them",
                            info.name));
    // The library copies whole nodes: their sizes must be what the range needs.
    const auto connectivity = cgns_node_dims(state, node + "/ElementConnectivity");
    if (!connectivity || connectivity->size() != 1)
      cgns_fail(file, node + "/ElementConnectivity", "missing node (or not a 1-D array)");
    const int64_t size = (*connectivity)[0];
    std::vector<cgsize_t> elements(static_cast<size_t>(std::max<int64_t>(size, 1)));
    if (info.kind == CgnsElementKind::mixed || info.kind == CgnsElementKind::polyhedral) {
      const auto offsets_dims = cgns_node_dims(state, node + "/ElementStartOffset");
      if (offsets_dims && (offsets_dims->size() != 1 || (*offsets_dims)[0] != count + 1))
        cgns_fail(file, node + "/ElementStartOffset",
                  fmt::format("holds {} offsets but ElementRange {}..{} needs {} (counts disagree)",
                              product(*offsets_dims), section.start, section.end, count + 1));
      if (info.kind == CgnsElementKind::polyhedral) {  // dropped whole
        for (int64_t e = 0; e < count; ++e) {
          if (section.type == CGNS_ENUMV(NFACE_n)) {
            ++volume_elements;
            Unsupported& u = unsupported[section.type];
            if (u.count++ == 0) u.section = node;
            u.kind = info.kind;
          }
        }
        continue;
      }
      // Every element holds at least its type code: a range longer than the connectivity is
      // refused before the offsets are sized by it.
      if (count < 1 || count > size)
        cgns_fail(file, node,
                  fmt::format("ElementRange {}..{} holds {} elements but ElementConnectivity only "
                              "{} entries (counts disagree)",
                              section.start, section.end, count, size));
      std::vector<cgsize_t> offsets(static_cast<size_t>(count + 1));
      if (cg_poly_elements_read(fn, B, Z, section.index, elements.data(), offsets.data(),
                                nullptr) != CG_OK)
        cgns_library_fail(file, node, "cannot read the MIXED elements");
      if (offsets[0] != 0 || offsets[static_cast<size_t>(count)] != size)
        cgns_fail(file, node + "/ElementStartOffset",
                  fmt::format("offsets run {}..{} but ElementConnectivity holds {} entries "
                              "(counts disagree)",
                              offsets[0], offsets[static_cast<size_t>(count)], size));
      for (int64_t e = 0; e < count; ++e) {
        const int64_t begin = offsets[static_cast<size_t>(e)];
        const int64_t end = offsets[static_cast<size_t>(e + 1)];
        if (end <= begin || end > size)
          cgns_fail(file, node + "/ElementStartOffset",
                    fmt::format("element {} has offsets {}..{} (not increasing, or past {})",
                                section.start + e, begin, end, size));
        const int type = static_cast<int>(elements[static_cast<size_t>(begin)]);
        const CgnsElementInfo element = cgns_element_info(type);
        if (element.kind == CgnsElementKind::mixed || element.kind == CgnsElementKind::polyhedral ||
            element.kind == CgnsElementKind::unknown || element.node_count < 1)
          cgns_fail(file, node + "/ElementConnectivity",
                    fmt::format("element {} has type code {} ({}), which a MIXED section cannot "
                                "hold",
                                section.start + e, type,
                                element.name.empty() ? "unknown" : element.name));
        if (end - begin != 1 + element.node_count)
          cgns_fail(file, node + "/ElementConnectivity",
                    fmt::format("element {} ({}) has {} nodes where {} needs {} (counts disagree)",
                                section.start + e, element.name, end - begin - 1, element.name,
                                element.node_count));
        add_element(type, elements.data() + begin + 1, node, section.start + e);
      }
      continue;
    }
    // One type for the whole section.
    if (size != count * info.node_count)
      cgns_fail(file, node + "/ElementConnectivity",
                fmt::format("holds {} node ids but {} elements of {} need {} (counts disagree)",
                            size, count, info.name, count * info.node_count));
    if (cg_elements_read(fn, B, Z, section.index, elements.data(), nullptr) != CG_OK)
      cgns_library_fail(file, node, "cannot read the elements");
    for (int64_t e = 0; e < count; ++e)
      add_element(section.type, elements.data() + e * info.node_count, node, section.start + e);
  }

  if (volume_elements != zone.info.cell_count)
    cgns_fail(file, zone.info.path,
              fmt::format("the zone declares {} cells but its sections hold {} volume elements "
                          "(counts disagree)",
                          zone.info.cell_count, volume_elements));
  if (!unsupported.empty() && !skip_unsupported) {
    const auto& [type, u] = *unsupported.begin();
    cgns_fail(file, u.section,
              fmt::format("{} {} elements ({}); hv reads the linear TETRA_4, PYRA_5, PENTA_6 and "
                          "HEXA_8 (--skip-unsupported-cells drops the others)",
                          u.count, cgns_element_info(type).name,
                          u.kind == CgnsElementKind::higher_order ? "higher-order" : "polyhedra"));
  }
  for (const auto& entry : unsupported) mesh.skipped += entry.second.count;
  if (mesh.cells.cell_count() == 0)
    cgns_fail(file, zone.info.path, "no cell hv can read (all elements are unsupported)");
}

// Structured zone: cell (i, j, k) is the hexahedron of vertices (i..i+1, j..j+1, k..k+1), i
// fastest, in the order that is positive for a right-handed (i, j, k) grid.
void make_structured(CgnsZoneState& zone) {
  const auto& d = zone.info.vertex_dims;
  auto vertex = [&](int64_t i, int64_t j, int64_t k) {
    return static_cast<int32_t>(i + d[0] * (j + d[1] * k));
  };
  CgnsMesh& mesh = zone.mesh;
  int64_t index = 0;
  for (int64_t k = 0; k + 1 < d[2]; ++k)
    for (int64_t j = 0; j + 1 < d[1]; ++j)
      for (int64_t i = 0; i + 1 < d[0]; ++i) {
        mesh.cells.add_cell(CellType::hexahedron,
                            {vertex(i, j, k), vertex(i + 1, j, k), vertex(i + 1, j + 1, k),
                             vertex(i, j + 1, k), vertex(i, j, k + 1), vertex(i + 1, j, k + 1),
                             vertex(i + 1, j + 1, k + 1), vertex(i, j + 1, k + 1)});
        mesh.volume_index.push_back(index++);
      }
}

}  // namespace

void read_cgns_mesh(CgnsReaderState& state, CgnsZoneState& zone, bool skip_unsupported) {
  if (zone.mesh.read && zone.mesh.skip_unsupported == skip_unsupported) return;
  ++state.counts.mesh_reads;
  zone.mesh = CgnsMesh{};
  zone.mesh.cells.name = zone.info.name;
  if (zone.info.structured)
    make_structured(zone);
  else
    read_sections(state, zone, skip_unsupported);
  zone.mesh.read = true;
  zone.mesh.skip_unsupported = skip_unsupported;
}

const std::vector<Vec3d>& read_cgns_points(CgnsReaderState& state, CgnsZoneState& zone, int grid) {
  if (zone.points_grid == grid) return zone.points;
  ++state.counts.coordinate_reads;
  const int fn = state.fn();
  const std::string node = zone.info.path + "/" + zone.grids[static_cast<size_t>(grid)];
  if (cg_goto(fn, state.base, "Zone_t", zone.zone, "GridCoordinates_t", grid + 1, "end") != CG_OK)
    cgns_library_fail(state.path, node, "cannot open the coordinates");
  int count = 0;
  if (cg_narrays(&count) != CG_OK)
    cgns_library_fail(state.path, node, "cannot list the coordinates");
  const int64_t n = zone.info.vertex_count;
  std::vector<Vec3d> points(static_cast<size_t>(n));
  const char* axes[3] = {"CoordinateX", "CoordinateY", "CoordinateZ"};
  bool found[3] = {false, false, false};
  std::vector<double> values;
  for (int a = 1; a <= count; ++a) {
    char name[33] = {};
    CGNS_ENUMT(DataType_t) type = CGNS_ENUMV(DataTypeNull);
    int rank = 0;
    cgsize_t dims[12] = {};
    if (cg_array_info(a, name, &type, &rank, dims) != CG_OK)
      cgns_library_fail(state.path, node, fmt::format("cannot read coordinate array {}", a));
    const std::string array = cgns_name(name, 32);
    const int axis = array == axes[0] ? 0 : array == axes[1] ? 1 : array == axes[2] ? 2 : -1;
    if (axis < 0) continue;
    int64_t size = rank > 0 ? 1 : 0;
    for (int d = 0; d < rank && d < 12; ++d) size *= dims[d];
    if (size != n)
      cgns_fail(
          state.path, node + "/" + array,
          fmt::format("holds {} values but the zone has {} vertices (counts disagree)", size, n));
    values.assign(static_cast<size_t>(n), 0.0);
    if (cg_array_read_as(a, CGNS_ENUMV(RealDouble), values.data()) != CG_OK)
      cgns_library_fail(state.path, node + "/" + array, "cannot read the coordinates");
    for (int64_t p = 0; p < n; ++p)
      points[static_cast<size_t>(p)][axis] = values[static_cast<size_t>(p)];
    found[axis] = true;
  }
  for (int axis = 0; axis < 3; ++axis)
    if (!found[axis])
      cgns_fail(state.path, node + "/" + axes[axis],
                "missing node (hv needs Cartesian coordinates)");
  for (int64_t p = 0; p < n; ++p) {
    const Vec3d& q = points[static_cast<size_t>(p)];
    if (!std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z))
      cgns_fail(state.path, node, fmt::format("vertex {} has a non-finite coordinate", p + 1));
  }
  zone.points = std::move(points);
  zone.points_grid = grid;
  return zone.points;
}

namespace {

// Angle units in force at the current cg_goto position, if any are declared there.
std::optional<bool> degrees_here() {
  CGNS_ENUMT(MassUnits_t) mass;
  CGNS_ENUMT(LengthUnits_t) length;
  CGNS_ENUMT(TimeUnits_t) time;
  CGNS_ENUMT(TemperatureUnits_t) temperature;
  CGNS_ENUMT(AngleUnits_t) angle;
  if (cg_units_read(&mass, &length, &time, &temperature, &angle) != CG_OK) return std::nullopt;
  if (angle == CGNS_ENUMV(Degree)) return true;
  if (angle == CGNS_ENUMV(Radian)) return false;
  return std::nullopt;
}

std::array<double, 9> rotation_xyz(const std::array<double, 3>& angle) {
  // R = Rz * Ry * Rx: about x first, then y, then z (fixed axes).
  const double cx = std::cos(angle[0]), sx = std::sin(angle[0]);
  const double cy = std::cos(angle[1]), sy = std::sin(angle[1]);
  const double cz = std::cos(angle[2]), sz = std::sin(angle[2]);
  return {cz * cy,
          cz * sy * sx - sz * cx,
          cz * sy * cx + sz * sx,
          sz * cy,
          sz * sy * sx + cz * cx,
          sz * sy * cx - cz * sx,
          -sy,
          cy * sx,
          cy * cx};
}

}  // namespace

DeclaredMotion read_cgns_motion(const CgnsReaderState& state, const CgnsZoneState& zone, int motion,
                                double time) {
  const int fn = state.fn();
  const std::string node = zone.info.path + "/" + zone.motions[static_cast<size_t>(motion)];
  if (cg_goto(fn, state.base, "Zone_t", zone.zone, "RigidGridMotion_t", motion + 1, "end") != CG_OK)
    cgns_library_fail(state.path, node, "cannot open the rigid motion");
  std::optional<bool> degrees = degrees_here();
  int count = 0;
  if (cg_narrays(&count) != CG_OK)
    cgns_library_fail(state.path, node, "cannot list the motion's arrays");
  std::map<std::string, std::vector<double>> arrays;
  for (int a = 1; a <= count; ++a) {
    char name[33] = {};
    CGNS_ENUMT(DataType_t) type = CGNS_ENUMV(DataTypeNull);
    int rank = 0;
    cgsize_t dims[12] = {};
    if (cg_array_info(a, name, &type, &rank, dims) != CG_OK)
      cgns_library_fail(state.path, node, fmt::format("cannot read array {}", a));
    const std::string array = cgns_name(name, 32);
    const bool origin = array == "OriginLocation";
    if (!origin && array != "RigidRotationAngle" && array != "RigidVelocity" &&
        array != "RigidRotationRate")
      continue;
    const bool shape_ok =
        origin ? rank == 2 && dims[0] == 3 && dims[1] == 2 : rank == 1 && dims[0] == 3;
    if (!shape_ok)
      cgns_fail(
          state.path, node + "/" + array,
          fmt::format("has dimensions [{}] where {} are needed (counts disagree)",
                      fmt::join(std::vector<cgsize_t>(dims, dims + std::clamp(rank, 0, 12)), ", "),
                      origin ? "[3, 2]" : "[3]"));
    std::vector<double> values(origin ? 6 : 3);
    if (cg_array_read_as(a, CGNS_ENUMV(RealDouble), values.data()) != CG_OK)
      cgns_library_fail(state.path, node + "/" + array, "cannot read the values");
    for (double v : values)
      if (!std::isfinite(v)) cgns_fail(state.path, node + "/" + array, "holds a non-finite value");
    if (array == "RigidRotationAngle") {
      // Units on the array itself win over those on the motion.
      if (cg_goto(fn, state.base, "Zone_t", zone.zone, "RigidGridMotion_t", motion + 1,
                  "DataArray_t", a, "end") == CG_OK)
        if (const auto own = degrees_here()) degrees = own;
      cg_goto(fn, state.base, "Zone_t", zone.zone, "RigidGridMotion_t", motion + 1, "end");
    }
    arrays[array] = std::move(values);
  }
  if (!degrees) {  // inherited from the zone or the base
    if (cg_goto(fn, state.base, "Zone_t", zone.zone, "end") == CG_OK) degrees = degrees_here();
    if (!degrees && cg_goto(fn, state.base, "end") == CG_OK) degrees = degrees_here();
  }
  const double to_radians = degrees.value_or(false) ? M_PI / 180.0 : 1.0;

  std::array<double, 3> angle{0, 0, 0}, before{0, 0, 0}, after{0, 0, 0};
  if (const auto it = arrays.find("RigidRotationAngle"); it != arrays.end()) {
    for (int a = 0; a < 3; ++a) angle[a] = it->second[a] * to_radians;
  } else if (const auto rate = arrays.find("RigidRotationRate"); rate != arrays.end()) {
    for (int a = 0; a < 3; ++a) angle[a] = rate->second[a] * to_radians * time;
  }
  if (const auto it = arrays.find("OriginLocation"); it != arrays.end()) {
    for (int a = 0; a < 3; ++a) {
      before[a] = it->second[a];
      after[a] = it->second[3 + a];
    }
  } else if (const auto velocity = arrays.find("RigidVelocity"); velocity != arrays.end()) {
    for (int a = 0; a < 3; ++a) after[a] = velocity->second[a] * time;
  }
  // p' = R (p - before) + after = R p + (after - R before).
  DeclaredMotion out;
  out.rotation = rotation_xyz(angle);
  for (int r = 0; r < 3; ++r) {
    double rotated = 0;
    for (int c = 0; c < 3; ++c) rotated += out.rotation[3 * r + c] * before[c];
    out.translation[r] = after[r] - rotated;
  }
  return out;
}

}  // namespace hv
