// CGNS near-body import: files written here with the CGNS library (tests/cgns_fixture.h) come
// back as the data they were written from: cell types and VTK node order (signed volumes per
// type), zones as blocks, structured zones as hexahedra, vertex and cell solutions, vectors from
// X/Y/Z components, steps from the iterative data with their rigid motions, IBLANK hole cells
// removed, and the mesh read once for the whole series.
#include <cgnslib.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cgns_fixture.h"
#include "core/error.h"
#include "import/cgns_elements.h"
#include "import/cgns_read.h"
#include "mesh/cell_geometry.h"
#include "tool_run.h"

namespace fs = std::filesystem;
using namespace hv;

namespace {

std::string scratch(const std::string& name) {
  return test::fresh_dir("cgns_import_" + name).string();
}

// The CGNS reference elements (SIDS node positions) of each linear type, one next to the other.
struct Reference {
  CGNS_ENUMT(ElementType_t) type;
  std::vector<Vec3d> nodes;
};
std::vector<Reference> reference_elements() {
  return {
      {CGNS_ENUMV(TETRA_4), {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}},
      {CGNS_ENUMV(PYRA_5), {{2, 0, 0}, {3, 0, 0}, {3, 1, 0}, {2, 1, 0}, {2.5, 0.5, 1}}},
      {CGNS_ENUMV(PENTA_6), {{4, 0, 0}, {5, 0, 0}, {4, 1, 0}, {4, 0, 1}, {5, 0, 1}, {4, 1, 1}}},
      {CGNS_ENUMV(HEXA_8),
       {{6, 0, 0}, {7, 0, 0}, {7, 1, 0}, {6, 1, 0}, {6, 0, 1}, {7, 0, 1}, {7, 1, 1}, {6, 1, 1}}},
  };
}

// One zone of the reference elements, as one MIXED section or one section per type; with
// `invert_hex` the hexahedron's top and bottom are swapped (a mirrored element).
std::string write_reference_file(const std::string& dir, bool mixed, bool invert_hex = false) {
  const std::string path = dir + (mixed ? "/mixed.cgns" : "/typed.cgns");
  int fn = 0, B = 0, Z = 0, S = 0;
  HV_CG(cg_open(path.c_str(), CG_MODE_WRITE, &fn));
  HV_CG(cg_base_write(fn, "Base", 3, 3, &B));
  std::vector<Vec3d> points;
  std::vector<std::vector<cgsize_t>> elements;
  for (const Reference& r : reference_elements()) {
    std::vector<cgsize_t> ids;
    for (const Vec3d& p : r.nodes) {
      points.push_back(p);
      ids.push_back(cgsize_t(points.size()));
    }
    if (invert_hex && r.type == CGNS_ENUMV(HEXA_8))
      for (int k = 0; k < 4; ++k) std::swap(ids[size_t(k)], ids[size_t(k) + 4]);
    elements.push_back(ids);
  }
  const cgsize_t size[3] = {cgsize_t(points.size()), 4, 0};
  HV_CG(cg_zone_write(fn, B, "Cells", size, CGNS_ENUMV(Unstructured), &Z));
  test::write_coords(fn, B, Z, points);
  const auto refs = reference_elements();
  if (mixed) {
    std::vector<cgsize_t> all, offsets{0};
    for (size_t e = 0; e < refs.size(); ++e) {
      all.push_back(refs[e].type);
      all.insert(all.end(), elements[e].begin(), elements[e].end());
      offsets.push_back(cgsize_t(all.size()));
    }
    HV_CG(cg_poly_section_write(fn, B, Z, "Mixed", CGNS_ENUMV(MIXED), 1, 4, 0, all.data(),
                                offsets.data(), &S));
  } else {
    for (size_t e = 0; e < refs.size(); ++e)
      HV_CG(cg_section_write(fn, B, Z, cg_ElementTypeName(refs[e].type), refs[e].type,
                             cgsize_t(e + 1), cgsize_t(e + 1), 0, elements[e].data(), &S));
  }
  HV_CG(cg_close(fn));
  return path;
}

// cgnscheck (Debian's cgns-convert) over a file: true when it reports no error.
bool cgnscheck_accepts(const std::string& path, std::string* output) {
  const std::string command = "cgnscheck " + path + " 2>&1";
  std::FILE* pipe = popen(command.c_str(), "r");
  if (pipe == nullptr) return false;
  char buffer[4096];
  size_t n = 0;
  while ((n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0) output->append(buffer, n);
  const int status = pclose(pipe);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 &&
         output->find("ERROR") == std::string::npos;
}

bool have_cgnscheck() {
  return std::system("command -v cgnscheck > /dev/null 2>&1") == 0;
}

}  // namespace

TEST_CASE("CGNS element types map to hv's cells; PENTA_6 winds the other way", "[cgns]") {
  CHECK(cgns_element_info(CGNS_ENUMV(TETRA_4)).cell == CellType::tetra);
  CHECK(cgns_element_info(CGNS_ENUMV(PYRA_5)).cell == CellType::pyramid);
  CHECK(cgns_element_info(CGNS_ENUMV(PENTA_6)).cell == CellType::wedge);
  CHECK(cgns_element_info(CGNS_ENUMV(HEXA_8)).cell == CellType::hexahedron);
  CHECK(cgns_element_info(CGNS_ENUMV(TETRA_10)).kind == CgnsElementKind::higher_order);
  CHECK(cgns_element_info(CGNS_ENUMV(HEXA_27)).kind == CgnsElementKind::higher_order);
  CHECK(cgns_element_info(CGNS_ENUMV(PYRA_P4_29)).kind == CgnsElementKind::higher_order);
  CHECK(cgns_element_info(CGNS_ENUMV(QUAD_4)).kind == CgnsElementKind::lower);
  CHECK(cgns_element_info(CGNS_ENUMV(TRI_6)).kind == CgnsElementKind::lower);
  CHECK(cgns_element_info(CGNS_ENUMV(NGON_n)).kind == CgnsElementKind::polyhedral);
  CHECK(cgns_element_info(CGNS_ENUMV(MIXED)).kind == CgnsElementKind::mixed);
  // The reference prism taken unchanged as a VTK wedge is inverted (what VTK 9.1's reader
  // hands over); mapped, it is positive.
  const Reference prism = reference_elements()[2];
  Vec3d unchanged[6], mapped[6];
  const int* order = cgns_to_vtk_order(CellType::wedge);
  for (int k = 0; k < 6; ++k) {
    unchanged[k] = prism.nodes[size_t(k)];
    mapped[k] = prism.nodes[size_t(order[k])];
  }
  CHECK(cell_signed_volume(CellType::wedge, unchanged) < 0);
  CHECK(cell_signed_volume(CellType::wedge, mapped) == Approx(0.5));
}

TEST_CASE("each CGNS reference element reads positive, unflipped, in VTK node order", "[cgns]") {
  const std::string dir = scratch("reference");
  for (const bool mixed : {true, false}) {
    INFO((mixed ? "MIXED section" : "one section per type"));
    const std::string path = write_reference_file(dir, mixed);
    const CgnsSeries series = open_cgns_series(path);
    REQUIRE(series.zones.size() == 1);
    ImportStats stats;
    const HybridStep step = read_cgns_step(series, 0, {}, &stats);
    CHECK(stats.flipped_cells == 0);
    const NearBodyBlock& block = step.blocks.at(0);
    REQUIRE(block.cell_count() == 4);
    const CellType expected[4] = {CellType::tetra, CellType::pyramid, CellType::wedge,
                                  CellType::hexahedron};
    const double volumes[4] = {1.0 / 6.0, 1.0 / 3.0, 0.5, 1.0};
    for (uint64_t c = 0; c < 4; ++c) {
      CHECK(CellType(block.cell_types[c]) == expected[c]);
      Vec3d nodes[8];
      for (int k = 0; k < block.cell_size(c); ++k)
        nodes[k] = block.points[size_t(block.cell_nodes(c)[k])];
      CHECK(cell_signed_volume(expected[c], nodes) == Approx(volumes[c]));
    }
    // The wedge's nodes: CGNS 1..6 (ids 9..14) as 1,3,2,4,6,5.
    const int32_t* wedge = block.cell_nodes(2);
    CHECK(std::vector<int32_t>(wedge, wedge + 6) == std::vector<int32_t>{9, 11, 10, 12, 14, 13});
  }
  // A mirrored element is fixed and counted.
  const CgnsSeries inverted = open_cgns_series(write_reference_file(dir, true, true));
  ImportStats stats;
  read_cgns_step(inverted, 0, {}, &stats);
  CHECK(stats.flipped_cells == 1);
}

TEST_CASE("a CGNS series reads as written: zones, cells, fields, motion, blanking", "[cgns]") {
  const std::string dir = scratch("series");
  const test::SeriesFixture fixture = test::write_series_fixture(dir, 4);
  if (have_cgnscheck()) {
    std::string output;
    INFO(output);
    CHECK(cgnscheck_accepts(fixture.cgns, &output));
  } else {
    WARN("cgnscheck (cgns-convert) is not installed; the fixture is not checked by it");
  }
  const CgnsSeries series = open_cgns_series(fixture.cgns);
  REQUIRE(series.times == std::vector<double>{0.0, 0.25, 0.5, 0.75});
  REQUIRE(series.zones.size() == 3);
  CHECK(series.zones[2].structured);
  CHECK(series.zones[2].vertex_dims == std::array<int64_t, 3>{5, 4, 4});

  const std::vector<FieldInfo> fields = list_cgns_fields(series);
  REQUIRE(fields.size() == 4);
  CHECK((fields[0].name == "IBLANK" && fields[0].association == Association::cell &&
         fields[0].blanking));
  CHECK((fields[1].name == "Velocity" && fields[1].components == 3));
  CHECK((fields[2].name == "density" && fields[2].association == Association::cell));
  CHECK((fields[3].name == "pressure" && fields[3].association == Association::point));

  for (size_t s = 0; s < 4; ++s) {
    INFO("step " << s);
    ImportStats stats;
    const HybridStep step = read_cgns_step(series, s, {}, &stats);
    CHECK(stats.flipped_cells == 0);
    const HybridStep& truth = fixture.truth[s];
    CHECK(step.time == truth.time);
    REQUIRE(step.blocks.size() == 3);
    for (size_t b = 0; b < 3; ++b) {
      const NearBodyBlock& got = step.blocks[b];
      const NearBodyBlock& want = truth.blocks[b];
      INFO("block " << want.name);
      CHECK(got.name == want.name);
      REQUIRE(got.points.size() == want.points.size());
      double worst = 0;
      for (size_t p = 0; p < got.points.size(); ++p)
        worst = std::max(worst, length(got.points[p] - want.points[p]));
      CHECK(worst < 1e-12);
      CHECK(got.cell_types == want.cell_types);
      CHECK(got.connectivity == want.connectivity);
      for (const char* name : {"pressure", "Velocity", "density"}) {
        const DataArray* a = find_array(got.arrays, name);
        const DataArray* e = find_array(want.arrays, name);
        REQUIRE(a != nullptr);
        CHECK(a->association == e->association);
        CHECK(a->components == e->components);
        CHECK(a->values == e->values);
      }
      // Blanking: the hole cells are gone, the array stays on the kept ones (1 or -1).
      const DataArray* iblank = find_array(got.arrays, "IBLANK");
      REQUIRE(iblank != nullptr);
      CHECK(iblank->tuple_count() == got.cell_count());
      CHECK(std::find(iblank->values.begin(), iblank->values.end(), 0.0f) == iblank->values.end());
      REQUIRE(got.motion.has_value());
      CHECK(got.motion->reference.find(want.name) != std::string::npos);
    }
  }
  // The elements and the reference coordinates were read once per zone, not once per step.
  const CgnsReadCounts counts = cgns_read_counts(series);
  CHECK(counts.mesh_reads == 3);
  CHECK(counts.coordinate_reads == 3);

  // Selected fields only (blanking always), a magnitude from the vector.
  ImportOptions options;
  options.fields = {"Velocity_magnitude"};
  options.magnitudes = {"Velocity"};
  const HybridStep some = read_cgns_step(series, 1, options);
  const NearBodyBlock& block = some.blocks[0];
  CHECK(find_array(block.arrays, "pressure") == nullptr);
  CHECK(find_array(block.arrays, "IBLANK") != nullptr);
  const DataArray* magnitude = find_array(block.arrays, "Velocity_magnitude");
  REQUIRE(magnitude != nullptr);
  const Vec3d v = test::fixture_velocity(fixture.truth[1].blocks[0].points[3]);
  CHECK(magnitude->values[3] == Approx(length(v)).epsilon(1e-6));
}

TEST_CASE("vertex IBLANK removes every cell that touches a hole node", "[cgns]") {
  const std::string dir = scratch("vertex_iblank");
  const std::string path = dir + "/one.cgns";
  const test::LatticeBlock lattice = test::lattice_block("z", {0, 0, 0}, {3, 1, 1}, 3, 1, 1);
  const NearBodyBlock& block = lattice.block;
  int fn = 0, B = 0, Z = 0, S = 0, F = 0;
  HV_CG(cg_open(path.c_str(), CG_MODE_WRITE, &fn));
  HV_CG(cg_base_write(fn, "Base", 3, 3, &B));
  const cgsize_t size[3] = {cgsize_t(block.points.size()), cgsize_t(block.cell_count()), 0};
  HV_CG(cg_zone_write(fn, B, "z", size, CGNS_ENUMV(Unstructured), &Z));
  test::write_coords(fn, B, Z, block.points);
  test::write_mixed_section(fn, B, Z, block, 1);
  std::vector<float> iblank(block.points.size(), 1.0f);
  iblank[0] = 0.0f;  // the corner at the origin: only the first cube's cells touch it
  HV_CG(cg_sol_write(fn, B, Z, "Solution", CGNS_ENUMV(Vertex), &S));
  HV_CG(cg_field_write(fn, B, Z, S, CGNS_ENUMV(RealSingle), "Iblank", iblank.data(), &F));
  HV_CG(cg_close(fn));
  uint64_t touching = 0;
  for (uint64_t c = 0; c < block.cell_count(); ++c)
    for (int k = 0; k < block.cell_size(c); ++k) touching += block.cell_nodes(c)[k] == 0 ? 1 : 0;
  REQUIRE(touching > 0);
  const HybridStep step = read_cgns_step(open_cgns_series(path), 0, {});
  CHECK(step.blocks[0].cell_count() == block.cell_count() - touching);
  CHECK(!step.blocks[0].motion.has_value());  // no RigidGridMotion: no declared motion
}
