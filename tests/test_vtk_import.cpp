// VTK XML time-series import: files written here with VTK's own writers (not by hv-synth) come
// back with identical counts and values, orientation fixed (both wedge orientations), and every
// kind of bad input is refused with exit code 3 and a message naming the file and the defect.
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <vtkAMRBox.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkInformation.h>
#include <vtkIntArray.h>
#include <vtkMultiBlockDataSet.h>
#include <vtkNew.h>
#include <vtkOverlappingAMR.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkStructuredData.h>
#include <vtkUniformGrid.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLImageDataWriter.h>
#include <vtkXMLMultiBlockDataWriter.h>
#include <vtkXMLUniformGridAMRWriter.h>
#include <vtkXMLUnstructuredGridWriter.h>
#include <catch2/catch.hpp>

#include "core/error.h"
#include "import/vtk_series.h"
#include "mesh/cell_geometry.h"
#include "tool_run.h"

namespace fs = std::filesystem;
using namespace hv;

namespace {

// A fresh directory under the build tree for one test case, with a trailing slash.
std::string scratch_dir(const std::string& name) {
  return test::fresh_dir("vtk_import_" + name).string() + "/";
}

enum class Mode { appended, raw, ascii, binary };

// One cell of each type next to each other along x, plus a wedge in gmsh's node order (bottom
// triangle counter-clockwise seen from the top, which is inverted in VTK's convention).
vtkNew<vtkUnstructuredGrid> make_cells(bool with_quadratic = false) {
  vtkNew<vtkUnstructuredGrid> grid;
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  auto add = [&](double x, double y, double z) {
    return static_cast<vtkIdType>(points->InsertNextPoint(x, y, z));
  };
  // tetra at x in [0,1]
  vtkIdType t[4] = {add(0, 0, 0), add(1, 0, 0), add(0, 1, 0), add(0, 0, 1)};
  grid->Allocate(8);
  // hexahedron at x in [2,3]
  vtkIdType h[8] = {add(2, 0, 0), add(3, 0, 0), add(3, 1, 0), add(2, 1, 0),
                    add(2, 0, 1), add(3, 0, 1), add(3, 1, 1), add(2, 1, 1)};
  // VTK wedge at x in [4,5]: bottom 0,1,2 clockwise seen from the top (+z).
  vtkIdType w[6] = {add(4, 0, 0), add(4, 1, 0), add(5, 0, 0),
                    add(4, 0, 1), add(4, 1, 1), add(5, 0, 1)};
  // gmsh wedge at x in [6,7]: bottom counter-clockwise seen from the top.
  vtkIdType g[6] = {add(6, 0, 0), add(7, 0, 0), add(6, 1, 0),
                    add(6, 0, 1), add(7, 0, 1), add(6, 1, 1)};
  // pyramid at x in [8,9]: base counter-clockwise seen from the apex.
  vtkIdType p[5] = {add(8, 0, 0), add(9, 0, 0), add(9, 1, 0), add(8, 1, 0), add(8.5, 0.5, 1)};
  grid->SetPoints(points);
  grid->InsertNextCell(VTK_TETRA, 4, t);
  grid->InsertNextCell(VTK_HEXAHEDRON, 8, h);
  grid->InsertNextCell(VTK_WEDGE, 6, w);
  grid->InsertNextCell(VTK_WEDGE, 6, g);
  grid->InsertNextCell(VTK_PYRAMID, 5, p);
  if (with_quadratic) {
    vtkIdType q[10];
    for (int k = 0; k < 4; ++k) q[k] = add(10 + (k == 1), k == 2, k == 3);
    for (int k = 4; k < 10; ++k) q[k] = add(10.25 + 0.05 * k, 0.2, 0.2);
    grid->InsertNextCell(VTK_QUADRATIC_TETRA, 10, q);
  }
  const vtkIdType n = points->GetNumberOfPoints();
  vtkNew<vtkDoubleArray> velocity;
  velocity->SetName("velocity");
  velocity->SetNumberOfComponents(3);
  vtkNew<vtkFloatArray> pressure;
  pressure->SetName("pressure");
  for (vtkIdType i = 0; i < n; ++i) {
    double xyz[3];
    points->GetPoint(i, xyz);
    velocity->InsertNextTuple3(xyz[0] + 0.5, -2.0 * xyz[1], 3.0 * xyz[2] + 0.25);
    pressure->InsertNextValue(static_cast<float>(1.0 + xyz[0] * xyz[1] - xyz[2]));
  }
  grid->GetPointData()->AddArray(velocity);
  grid->GetPointData()->AddArray(pressure);
  vtkNew<vtkIntArray> cell_id;
  cell_id->SetName("cell_id");
  for (vtkIdType c = 0; c < grid->GetNumberOfCells(); ++c) cell_id->InsertNextValue(100 + c);
  grid->GetCellData()->AddArray(cell_id);
  return grid;
}

void write_vtu(vtkUnstructuredGrid* grid, const std::string& path, Mode mode = Mode::appended) {
  vtkNew<vtkXMLUnstructuredGridWriter> writer;
  writer->SetFileName(path.c_str());
  writer->SetInputData(grid);
  if (mode == Mode::ascii) writer->SetDataModeToAscii();
  if (mode == Mode::binary) writer->SetDataModeToBinary();
  if (mode == Mode::appended || mode == Mode::raw) writer->SetDataModeToAppended();
  if (mode == Mode::raw) writer->EncodeAppendedDataOff();
  REQUIRE(writer->Write() == 1);
}

// A two-level overlapping AMR: level 0 one 4^3 patch with spacing 1, level 1 one 4^3 patch
// refining level-0 cells [1,2]^3. Cell data "density" = x + 10 y + 100 z of the cell centre,
// point data "temperature" = x - z.
double density_at(double x, double y, double z) {
  return x + 10 * y + 100 * z;
}

vtkNew<vtkUniformGrid> make_patch(const double origin[3], double h, int cells) {
  vtkNew<vtkUniformGrid> grid;
  grid->SetOrigin(origin[0], origin[1], origin[2]);
  grid->SetSpacing(h, h, h);
  grid->SetDimensions(cells + 1, cells + 1, cells + 1);
  vtkNew<vtkDoubleArray> density;
  density->SetName("density");
  for (int k = 0; k < cells; ++k)
    for (int j = 0; j < cells; ++j)
      for (int i = 0; i < cells; ++i)
        density->InsertNextValue(density_at(origin[0] + (i + 0.5) * h, origin[1] + (j + 0.5) * h,
                                            origin[2] + (k + 0.5) * h));
  grid->GetCellData()->AddArray(density);
  vtkNew<vtkFloatArray> temperature;
  temperature->SetName("temperature");
  for (int k = 0; k <= cells; ++k)
    for (int j = 0; j <= cells; ++j)
      for (int i = 0; i <= cells; ++i)
        temperature->InsertNextValue(static_cast<float>(i * h - k * h + origin[0] - origin[2]));
  grid->GetPointData()->AddArray(temperature);
  return grid;
}

void write_vthb(const std::string& path, double origin_x = -2.0) {
  vtkNew<vtkOverlappingAMR> amr;
  const int blocks[2] = {1, 1};
  amr->Initialize(2, blocks);
  const double origin[3] = {origin_x, 0, 0};
  amr->SetOrigin(origin);
  amr->SetGridDescription(VTK_XYZ_GRID);
  const double h0[3] = {1, 1, 1}, h1[3] = {0.5, 0.5, 0.5};
  amr->SetSpacing(0, h0);
  amr->SetSpacing(1, h1);
  amr->SetRefinementRatio(0, 2);
  const int lo0[3] = {0, 0, 0}, hi0[3] = {3, 3, 3};
  const int lo1[3] = {2, 2, 2}, hi1[3] = {5, 5, 5};
  amr->SetAMRBox(0, 0, vtkAMRBox(lo0, hi0));
  amr->SetAMRBox(1, 0, vtkAMRBox(lo1, hi1));
  auto level0 = make_patch(origin, 1.0, 4);
  const double origin1[3] = {origin_x + 1, 1, 1};
  auto level1 = make_patch(origin1, 0.5, 4);
  amr->SetDataSet(0, 0, level0);
  amr->SetDataSet(1, 0, level1);
  vtkNew<vtkXMLUniformGridAMRWriter> writer;
  writer->SetFileName(path.c_str());
  writer->SetInputData(amr);
  REQUIRE(writer->Write() == 1);
}

void write_text(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

struct PvdItem {
  double time;
  int part;
  std::string file;
  std::string name;
};

void write_pvd(const std::string& path, const std::vector<PvdItem>& items) {
  std::string text =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n  <Collection>\n";
  for (const PvdItem& item : items)
    text +=
        fmt::format("    <DataSet timestep=\"{}\" part=\"{}\" file=\"{}\"{}/>\n", item.time,
                    item.part, item.file, item.name.empty() ? "" : " name=\"" + item.name + "\"");
  text += "  </Collection>\n</VTKFile>\n";
  write_text(path, text);
}

// Runs `body`, which must throw hv::Error with exit code 3 and a message holding every piece.
std::string base64_encode(const std::string& bytes) {
  static const char* kDigits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < bytes.size(); i += 3) {
    uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
    if (i + 1 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
    if (i + 2 < bytes.size()) v |= uint32_t(uint8_t(bytes[i + 2]));
    out += kDigits[(v >> 18) & 63];
    out += kDigits[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? kDigits[(v >> 6) & 63] : '=';
    out += i + 2 < bytes.size() ? kDigits[v & 63] : '=';
  }
  return out;
}

std::string base64_decode(const std::string& text) {
  auto value = [](char c) -> uint32_t {
    if (c >= 'A' && c <= 'Z') return uint32_t(c - 'A');
    if (c >= 'a' && c <= 'z') return uint32_t(c - 'a' + 26);
    if (c >= '0' && c <= '9') return uint32_t(c - '0' + 52);
    return c == '+' ? 62 : c == '/' ? 63 : 0;
  };
  std::string out;
  for (size_t i = 0; i + 3 < text.size(); i += 4) {
    const uint32_t v = value(text[i]) << 18 | value(text[i + 1]) << 12 | value(text[i + 2]) << 6 |
                       value(text[i + 3]);
    out += char((v >> 16) & 0xff);
    out += char((v >> 8) & 0xff);
    out += char(v & 0xff);
  }
  return out;
}

void require_invalid(const std::function<void()>& body, const std::vector<std::string>& pieces) {
  try {
    body();
    FAIL("no error was raised");
  } catch (const Error& e) {
    INFO(e.what());
    CHECK(e.code() == ExitCode::invalid_input);
    CHECK(static_cast<int>(e.code()) == 3);
    for (const std::string& piece : pieces)
      CHECK(std::string(e.what()).find(piece) != std::string::npos);
  }
}

const DataArray& array_named(const std::vector<DataArray>& arrays, const std::string& name) {
  const DataArray* a = find_array(arrays, name);
  REQUIRE(a != nullptr);
  return *a;
}

}  // namespace

TEST_CASE("a VTK-written .vtu of every cell type imports with identical values", "[vtk_import]") {
  for (Mode mode : {Mode::appended, Mode::raw, Mode::ascii, Mode::binary}) {
    INFO("mode " << static_cast<int>(mode));
    const std::string dir = scratch_dir("cells" + std::to_string(static_cast<int>(mode)));
    auto grid = make_cells();
    write_vtu(grid, dir + "block.vtu", mode);
    write_pvd(dir + "series.pvd", {{0.5, 0, "block.vtu", "wing"}});

    const Series series = open_series(dir + "series.pvd");
    REQUIRE(series.steps.size() == 1);
    CHECK(series.steps[0].near_body_names == std::vector<std::string>{"wing"});
    ImportStats stats;
    const HybridStep step = read_step(series, 0, {}, &stats);
    CHECK(step.index == 0);
    CHECK(step.time == 0.5);
    REQUIRE(step.blocks.size() == 1);
    const NearBodyBlock& block = step.blocks[0];
    CHECK(block.name == "wing");
    REQUIRE(block.points.size() == static_cast<size_t>(grid->GetNumberOfPoints()));
    REQUIRE(block.cell_count() == 5);
    CHECK(block.cell_types == std::vector<uint8_t>{10, 12, 13, 13, 14});
    // Exactly the gmsh-ordered wedge was flipped; every cell is now positive.
    CHECK(stats.flipped_cells == 1);
    CHECK(stats.skipped_cells == 0);
    for (uint64_t c = 0; c < block.cell_count(); ++c) {
      Vec3d nodes[8];
      for (int k = 0; k < block.cell_size(c); ++k)
        nodes[k] = block.points[static_cast<size_t>(block.cell_nodes(c)[k])];
      CHECK(cell_signed_volume(static_cast<CellType>(block.cell_types[c]), nodes) > 0);
    }
    // The VTK wedge keeps its node order; the gmsh one has its triangles' winding swapped.
    CHECK(std::vector<int32_t>(block.cell_nodes(2), block.cell_nodes(2) + 6) ==
          std::vector<int32_t>{12, 13, 14, 15, 16, 17});
    const std::vector<int32_t> gmsh(block.cell_nodes(3), block.cell_nodes(3) + 6);
    CHECK(gmsh != std::vector<int32_t>{18, 19, 20, 21, 22, 23});
    CHECK(std::is_permutation(gmsh.begin(), gmsh.end(),
                              std::vector<int32_t>{18, 19, 20, 21, 22, 23}.begin()));
    for (size_t p = 0; p < block.points.size(); ++p) {
      double xyz[3];
      grid->GetPoint(static_cast<vtkIdType>(p), xyz);
      CHECK(block.points[p] == Vec3d(xyz[0], xyz[1], xyz[2]));
    }
    const DataArray& velocity = array_named(block.arrays, "velocity");
    CHECK(velocity.association == Association::point);
    CHECK(velocity.components == 3);
    const DataArray& pressure = array_named(block.arrays, "pressure");
    const DataArray& cell_id = array_named(block.arrays, "cell_id");
    CHECK(cell_id.association == Association::cell);
    for (size_t p = 0; p < block.points.size(); ++p) {
      const Vec3d x = block.points[p];
      CHECK(velocity.values[3 * p] == static_cast<float>(x.x + 0.5));
      CHECK(velocity.values[3 * p + 1] == static_cast<float>(-2.0 * x.y));
      CHECK(velocity.values[3 * p + 2] == static_cast<float>(3.0 * x.z + 0.25));
      CHECK(pressure.values[p] == static_cast<float>(1.0 + x.x * x.y - x.z));
    }
    CHECK(cell_id.values == std::vector<float>{100, 101, 102, 103, 104});
  }
}

TEST_CASE("a VTK-written .vtm gives one block per leaf, named by the multiblock", "[vtk_import]") {
  const std::string dir = scratch_dir("vtm");
  vtkNew<vtkMultiBlockDataSet> blocks;
  auto hub = make_cells();
  auto blade = make_cells();
  blocks->SetNumberOfBlocks(2);
  blocks->SetBlock(0, hub);
  blocks->SetBlock(1, blade);
  blocks->GetMetaData(0u)->Set(vtkCompositeDataSet::NAME(), "hub");
  blocks->GetMetaData(1u)->Set(vtkCompositeDataSet::NAME(), "blade");
  vtkNew<vtkXMLMultiBlockDataWriter> writer;
  writer->SetFileName((dir + "rotor.vtm").c_str());
  writer->SetInputData(blocks);
  REQUIRE(writer->Write() == 1);
  write_pvd(dir + "series.pvd", {{0, 0, "rotor.vtm", ""}, {1, 0, "rotor.vtm", ""}});
  const Series series = open_series(dir + "series.pvd");
  ImportStats stats;
  const HybridStep step = read_step(series, 1, {}, &stats);
  REQUIRE(step.blocks.size() == 2);
  CHECK(step.blocks[0].name == "hub");
  CHECK(step.blocks[1].name == "blade");
  CHECK(stats.flipped_cells == 2);
  CHECK(step.blocks[1].cell_count() == 5);
  CHECK(array_named(step.blocks[1].arrays, "cell_id").values.size() == 5);
}

TEST_CASE("fields, magnitudes and list_fields", "[vtk_import]") {
  const std::string dir = scratch_dir("fields");
  write_vtu(make_cells(), dir + "block.vtu");
  write_vthb(dir + "amr.vthb");
  write_pvd(dir + "series.pvd", {{0, 0, "block.vtu", ""}, {0, 0, "amr.vthb", ""}});
  const Series series = open_series(dir + "series.pvd");
  CHECK(series.steps[0].near_body_names == std::vector<std::string>{"part0"});

  const std::vector<FieldInfo> fields = list_fields(series);
  auto has = [&](const std::string& name, Association association, int components, bool near_body,
                 bool amr) {
    for (const FieldInfo& f : fields)
      if (f.name == name && f.association == association)
        return f.components == components && f.near_body == near_body && f.amr == amr;
    return false;
  };
  CHECK(fields.size() == 5);
  CHECK(has("velocity", Association::point, 3, true, false));
  CHECK(has("pressure", Association::point, 1, true, false));
  CHECK(has("cell_id", Association::cell, 1, true, false));
  CHECK(has("density", Association::cell, 1, false, true));
  CHECK(has("temperature", Association::point, 1, false, true));

  ImportOptions options;
  options.fields = {"velocity_magnitude", "density"};
  options.magnitudes = {"velocity"};
  const HybridStep step = read_step(series, 0, options);
  const NearBodyBlock& block = step.blocks.at(0);
  REQUIRE(block.arrays.size() == 1);
  const DataArray& magnitude = block.arrays[0];
  CHECK(magnitude.name == "velocity_magnitude");
  CHECK(magnitude.components == 1);
  for (size_t p = 0; p < block.points.size(); ++p) {
    const Vec3d x = block.points[p];
    const double expected = std::sqrt(std::pow(float(x.x + 0.5), 2) + std::pow(float(-2 * x.y), 2) +
                                      std::pow(float(3 * x.z + 0.25), 2));
    CHECK(magnitude.values[p] == Approx(expected).epsilon(1e-6));
  }
  for (const AmrPatch& patch : step.amr.patches) {
    REQUIRE(patch.arrays.size() == 1);
    CHECK(patch.arrays[0].name == "density");
  }
  ImportOptions unknown;
  unknown.fields = {"vorticity"};
  require_invalid([&] { read_step(series, 0, unknown); }, {"no field 'vorticity'", "velocity"});
  ImportOptions scalar_magnitude;
  scalar_magnitude.magnitudes = {"pressure"};
  require_invalid([&] { read_step(series, 0, scalar_magnitude); },
                  {"block.vtu", "'pressure' has 1 component"});
}

TEST_CASE("a VTK-written .vthb imports with its boxes, ratios and values", "[vtk_import]") {
  const std::string dir = scratch_dir("amr");
  write_vthb(dir + "amr.vthb");
  write_pvd(dir + "series.pvd", {{1.0, 0, "amr.vthb", ""}, {2.0, 0, "amr.vthb", ""}});
  const Series series = open_series(dir + "series.pvd");
  REQUIRE(series.steps.size() == 2);
  CHECK(series.steps[1].amr_file == dir + "amr.vthb");
  const HybridStep step = read_step(series, 1, {});
  CHECK(step.index == 1);
  CHECK(step.time == 2.0);
  CHECK(step.blocks.empty());
  const AmrHierarchy& amr = step.amr;
  CHECK(amr.origin == Vec3d(-2, 0, 0));
  CHECK(amr.spacing == Vec3d(1, 1, 1));
  CHECK(amr.refinement_ratios == std::vector<int32_t>{2});
  REQUIRE(amr.patches.size() == 2);
  CHECK(amr.level_count() == 2);
  const AmrPatch& fine = amr.patches[1];
  CHECK(fine.level == 1);
  CHECK(fine.box.lo == std::array<int32_t, 3>{2, 2, 2});
  CHECK(fine.box.hi == std::array<int32_t, 3>{5, 5, 5});
  for (const AmrPatch& patch : amr.patches) {
    const DataArray& density = array_named(patch.arrays, "density");
    REQUIRE(density.tuple_count() == static_cast<uint64_t>(patch.box.cell_count()));
    const DataArray& temperature = array_named(patch.arrays, "temperature");
    CHECK(temperature.tuple_count() ==
          static_cast<uint64_t>(patch.expected_tuples(Association::point)));
    const Vec3d h = amr.level_spacing(patch.level);
    const auto dims = patch.box.cell_dims();
    size_t t = 0;
    for (int k = 0; k < dims[2]; ++k)
      for (int j = 0; j < dims[1]; ++j)
        for (int i = 0; i < dims[0]; ++i, ++t) {
          const double x = amr.origin.x + (patch.box.lo[0] + i + 0.5) * h.x;
          const double y = amr.origin.y + (patch.box.lo[1] + j + 0.5) * h.y;
          const double z = amr.origin.z + (patch.box.lo[2] + k + 0.5) * h.z;
          CHECK(density.values[t] == static_cast<float>(density_at(x, y, z)));
        }
  }
}

TEST_CASE("unsupported cells are rejected by type and count, or skipped", "[vtk_import]") {
  const std::string dir = scratch_dir("unsupported");
  write_vtu(make_cells(true), dir + "block.vtu");
  write_pvd(dir + "series.pvd", {{0, 0, "block.vtu", ""}});
  const Series series = open_series(dir + "series.pvd");
  require_invalid([&] { read_step(series, 0, {}); },
                  {"block.vtu", "1 'quadratic tetra' (VTK id 24)", "--skip-unsupported-cells"});
  ImportOptions skip;
  skip.skip_unsupported_cells = true;
  ImportStats stats;
  const HybridStep step = read_step(series, 0, skip, &stats);
  CHECK(stats.skipped_cells == 1);
  CHECK(stats.flipped_cells == 1);
  REQUIRE(step.blocks[0].cell_count() == 5);
  CHECK(array_named(step.blocks[0].arrays, "cell_id").values ==
        std::vector<float>{100, 101, 102, 103, 104});
}

TEST_CASE("overset holes in a VTK-written .vtu (IBLANK, vtkGhostType) are removed",
          "[vtk_import]") {
  const std::string dir = scratch_dir("blanking");
  auto read_with = [&](const std::string& file, vtkUnstructuredGrid* grid,
                       const ImportOptions& options, ImportStats& stats) {
    write_vtu(grid, dir + file + ".vtu");
    write_pvd(dir + file + ".pvd", {{0, 0, file + ".vtu", ""}});
    return read_step(open_series(dir + file + ".pvd"), 0, options, &stats);
  };
  auto cell_ids = [](const HybridStep& step) {
    return array_named(step.blocks[0].arrays, "cell_id").values;
  };
  ImportOptions only_pressure;
  only_pressure.fields = {"pressure", "cell_id"};
  {
    // Cell IBLANK: 0 is a hole, -1 (a fringe cell) and 1 stay; read whatever --fields says.
    vtkNew<vtkUnstructuredGrid> grid = make_cells();
    vtkNew<vtkIntArray> iblank;
    iblank->SetName("IBLANK");
    for (int v : {1, 0, -1, 1, 1}) iblank->InsertNextValue(v);
    grid->GetCellData()->AddArray(iblank);
    for (const ImportOptions& options : {ImportOptions{}, only_pressure}) {
      ImportStats stats;
      const HybridStep step = read_with("cell_iblank", grid, options, stats);
      CHECK(stats.blanked_cells == 1);
      CHECK(cell_ids(step) == std::vector<float>{100, 102, 103, 104});
    }
  }
  {
    // vtkGhostType: HIDDENCELL (32) goes, DUPLICATECELL (1) alone stays.
    vtkNew<vtkUnstructuredGrid> grid = make_cells();
    vtkNew<vtkUnsignedCharArray> ghost;
    ghost->SetName("vtkGhostType");
    for (int v : {1, 0, 0, 0, 32 | 1}) ghost->InsertNextValue(static_cast<unsigned char>(v));
    grid->GetCellData()->AddArray(ghost);
    ImportStats stats;
    const HybridStep step = read_with("cell_ghost", grid, only_pressure, stats);
    CHECK(stats.blanked_cells == 1);
    CHECK(cell_ids(step) == std::vector<float>{100, 101, 102, 103});
  }
  {
    // Point iblank 0, and a HIDDENPOINT (2) ghost point: every cell touching one goes.
    vtkNew<vtkUnstructuredGrid> grid = make_cells();
    vtkNew<vtkFloatArray> iblank;
    iblank->SetName("iblank");
    vtkNew<vtkUnsignedCharArray> ghost;
    ghost->SetName("vtkGhostType");
    for (vtkIdType p = 0; p < grid->GetNumberOfPoints(); ++p) {
      iblank->InsertNextValue(p == 0 ? 0.0f : 1.0f);                       // the tetra's first node
      ghost->InsertNextValue(static_cast<unsigned char>(p == 5 ? 2 : 0));  // the hexahedron's
    }
    grid->GetPointData()->AddArray(iblank);
    grid->GetPointData()->AddArray(ghost);
    ImportStats stats;
    const HybridStep step = read_with("point_blank", grid, {}, stats);
    CHECK(stats.blanked_cells == 2);
    CHECK(cell_ids(step) == std::vector<float>{102, 103, 104});
  }
  {
    vtkNew<vtkUnstructuredGrid> grid = make_cells();
    vtkNew<vtkIntArray> iblank;
    iblank->SetName("IBLANK");
    for (int c = 0; c < 5; ++c) iblank->InsertNextValue(0);
    grid->GetCellData()->AddArray(iblank);
    ImportStats stats;
    require_invalid([&] { read_with("all_blank", grid, {}, stats); },
                    {"all_blank.vtu", "every cell is blanked"});
  }
}

TEST_CASE("bad series indexes are refused naming the file and line", "[vtk_import]") {
  const std::string dir = scratch_dir("bad_pvd");
  write_vtu(make_cells(), dir + "a.vtu");
  write_vthb(dir + "amr.vthb");
  require_invalid([&] { open_series(dir + "none.pvd"); }, {"none.pvd", "cannot open"});
  write_pvd(dir + "missing.pvd", {{0, 0, "a.vtu", ""}, {1, 0, "gone.vtu", ""}});
  require_invalid([&] { open_series(dir + "missing.pvd"); },
                  {"missing.pvd:5", "gone.vtu", "does not exist"});
  write_text(dir + "notime.pvd",
             "<VTKFile type=\"Collection\">\n<Collection>\n<DataSet file=\"a.vtu\"/>\n"
             "</Collection>\n</VTKFile>\n");
  require_invalid([&] { open_series(dir + "notime.pvd"); },
                  {"notime.pvd:3", "no 'timestep' attribute"});
  write_text(
      dir + "cut.pvd",
      "<VTKFile type=\"Collection\">\n<Collection>\n<DataSet timestep=\"0\" file=\"a.vtu\"/>");
  require_invalid([&] { open_series(dir + "cut.pvd"); }, {"cut.pvd", "truncated"});
  write_text(dir + "kind.pvd", "<VTKFile type=\"UnstructuredGrid\">\n</VTKFile>\n");
  require_invalid([&] { open_series(dir + "kind.pvd"); },
                  {"kind.pvd", "dataset type 'UnstructuredGrid'", "'Collection'"});
  write_pvd(dir + "two_amr.pvd", {{0, 0, "amr.vthb", ""}, {0, 1, "amr.vthb", ""}});
  require_invalid([&] { open_series(dir + "two_amr.pvd"); }, {"two_amr.pvd:5", "second AMR file"});
  write_pvd(dir + "parts.pvd", {{0, 0, "a.vtu", ""}, {0, 1, "a.vtu", ""}, {1, 0, "a.vtu", ""}});
  require_invalid([&] { open_series(dir + "parts.pvd"); },
                  {"parts.pvd:6", "time 1", "'part0' (.vtu)", "'part1'"});
  write_text(dir + "empty.pvd",
             "<VTKFile type=\"Collection\">\n<Collection>\n</Collection>\n</VTKFile>\n");
  require_invalid([&] { open_series(dir + "empty.pvd"); }, {"empty.pvd", "no DataSet"});
}

TEST_CASE("bad data files are refused with exit 3 naming the file", "[vtk_import]") {
  const std::string dir = scratch_dir("bad_data");
  auto grid = make_cells();
  write_vtu(grid, dir + "good.vtu");
  const std::string good = read_text(dir + "good.vtu");
  auto series_of = [&](const std::string& file) {
    write_pvd(dir + "s.pvd", {{0, 0, file, ""}});
    return open_series(dir + "s.pvd");
  };

  SECTION("truncated appended data") {
    write_text(dir + "cut.vtu", good.substr(0, good.size() * 2 / 3));
    require_invalid([&] { read_step(series_of("cut.vtu"), 0, {}); }, {"cut.vtu", "truncated"});
  }
  SECTION("truncated markup") {
    write_text(dir + "cut.vtu", good.substr(0, good.find("<AppendedData") - 20));
    require_invalid([&] { read_step(series_of("cut.vtu"), 0, {}); }, {"cut.vtu", "truncated"});
  }
  SECTION("an empty file") {
    write_text(dir + "zero.vtu", "");
    require_invalid([&] { read_step(series_of("zero.vtu"), 0, {}); }, {"zero.vtu", "empty file"});
  }
  write_vtu(grid, dir + "good_raw.vtu", Mode::raw);
  const std::string good_raw = read_text(dir + "good_raw.vtu");
  write_vtu(grid, dir + "good_binary.vtu", Mode::binary);
  const std::string good_binary = read_text(dir + "good_binary.vtu");
  write_vtu(grid, dir + "good_ascii.vtu", Mode::ascii);
  const std::string good_ascii = read_text(dir + "good_ascii.vtu");
  SECTION("declared counts larger than the data") {
    // Appended (base64, raw) and inline (base64, ASCII) data: each is checked before VTK
    // allocates what the counts declare.
    for (const std::string* source : {&good, &good_raw, &good_binary, &good_ascii}) {
      std::string text = *source;
      const size_t at = text.find("NumberOfPoints=\"");
      REQUIRE(at != std::string::npos);
      const size_t end = text.find('"', at + 16);
      text.replace(at + 16, end - at - 16, "900000000");
      write_text(dir + "big.vtu", text);
      require_invalid([&] { read_step(series_of("big.vtu"), 0, {}); },
                      {"big.vtu", "DataArray 'velocity'", "disagree"});
    }
  }
  SECTION("a corrupt block header in the appended data") {
    for (const std::string* source : {&good, &good_raw}) {
      std::string text = *source;
      const size_t data = text.find('_', text.find("<AppendedData")) + 1;
      // The first array's compression header: its block count becomes huge.
      text[data + 2] = source == &good ? 'z' : '\x7f';
      write_text(dir + "corrupt.vtu", text);
      require_invalid([&] { read_step(series_of("corrupt.vtu"), 0, {}); },
                      {"corrupt.vtu", "DataArray 'velocity'", "corrupt compression header"});
    }
  }
  SECTION("a compressed block that claims more than its compressed bytes can hold") {
    // VTK would allocate the 2 GiB the header claims before decompressing anything (found by
    // fuzzing). The connectivity array has no count of its own to compare with.
    const int header = good_raw.find("header_type=\"UInt64\"") != std::string::npos ? 8 : 4;
    auto set_word = [&](std::string& bytes, size_t at, uint64_t value) {
      for (int b = 0; b < header; ++b) bytes[at + size_t(b)] = char((value >> (8 * b)) & 0xff);
    };
    {  // appended raw: the header words in place
      std::string text = good_raw;
      const size_t tag = text.find("Name=\"connectivity\"");
      REQUIRE(tag != std::string::npos);
      const size_t offset = std::stoul(text.substr(text.find("offset=\"", tag) + 8));
      const size_t at = text.find('_', text.find("<AppendedData")) + 1 + offset;
      set_word(text, at, 1);                           // one block
      set_word(text, at + header, uint64_t(1) << 31);  // of 2 GiB
      set_word(text, at + 2 * header, 0);              // and no partial last block
      write_text(dir + "claim.vtu", text);
      require_invalid([&] { read_step(series_of("claim.vtu"), 0, {}); },
                      {"claim.vtu", "DataArray 'connectivity'",
                       "block 0 declares 2147483648 uncompressed bytes", "vtkZLibDataCompressor"});
    }
    {  // inline base64: the header is a base64 unit of its own, decoded, changed, re-encoded
      std::string text = good_binary;
      const size_t tag = text.find("Name=\"connectivity\"");
      REQUIRE(tag != std::string::npos);
      const size_t at = text.find_first_not_of(" \n", text.find('>', tag) + 1);
      const size_t chars = (size_t(4 * header) + 2) / 3 * 4;  // 3 words and one block size
      std::string words = base64_decode(text.substr(at, chars));
      REQUIRE(words.size() >= size_t(4 * header));
      words.resize(size_t(4 * header));
      REQUIRE(words[0] == 1);  // one block
      set_word(words, size_t(header), uint64_t(1) << 31);
      set_word(words, size_t(2 * header), 0);
      text.replace(at, chars, base64_encode(words));
      write_text(dir + "claim_inline.vtu", text);
      require_invalid([&] { read_step(series_of("claim_inline.vtu"), 0, {}); },
                      {"claim_inline.vtu", "DataArray 'connectivity'",
                       "block 0 declares 2147483648 uncompressed bytes", "vtkZLibDataCompressor"});
    }
  }
  SECTION("an array of a type VTK cannot create") {
    // VTK's reader went on past such an array and allocated a 7.5 GB block list (fuzzing).
    std::string text = good_raw;
    const size_t tag = text.find("Name=\"offsets\"");
    const size_t type = text.find("type=\"Int64\"", text.rfind('<', tag));
    REQUIRE(type < tag);
    text.replace(type, 12, "type=\"Inheadt64\"");
    write_text(dir + "type.vtu", text);
    require_invalid(
        [&] { read_step(series_of("type.vtu"), 0, {}); },
        {"type.vtu", "DataArray 'offsets'", "type 'Inheadt64' is not a VTK XML data type"});
  }
  SECTION("an appended array without a format attribute") {
    // VTK reads an array with an offset from the appended data even when its `format` is
    // missing; the pre-scan took it for ASCII and VTK allocated the 1.3 GB its header claimed
    // (fuzzing, 2026-12-25: `RangeMformat="appended"` in place of `format="appended"`).
    std::filesystem::copy_file(
        std::string(HV_SOURCE_DIR) + "/tests/fuzz/corpus/vtk_xml/regress_offset_without_format.vtu",
        dir + "no_format.vtu", std::filesystem::copy_options::overwrite_existing);
    require_invalid([&] { read_step(series_of("no_format.vtu"), 0, {}); },
                    {"no_format.vtu", "DataArray 'connectivity'"});
  }
  SECTION("a last cell offset past the connectivity") {
    // VTK sizes the connectivity by the last offset before reading it: every header right,
    // the last offset 2^32 larger (a fuzzed file made VTK allocate 32 GB).
    vtkNew<vtkXMLUnstructuredGridWriter> writer;
    writer->SetFileName((dir + "plain.vtu").c_str());
    writer->SetInputData(grid);
    writer->SetDataModeToAppended();
    writer->EncodeAppendedDataOff();
    writer->SetCompressorTypeToNone();
    REQUIRE(writer->Write() == 1);
    std::string text = read_text(dir + "plain.vtu");
    const int header = text.find("header_type=\"UInt64\"") != std::string::npos ? 8 : 4;
    const size_t tag = text.find("Name=\"offsets\"");
    REQUIRE(tag != std::string::npos);
    REQUIRE(text.find("type=\"Int64\"", text.rfind('<', tag)) < tag);
    const size_t offset = std::stoul(text.substr(text.find("offset=\"", tag) + 8));
    const size_t at = text.find('_', text.find("<AppendedData")) + 1 + offset;
    uint64_t bytes = 0;
    std::memcpy(&bytes, text.data() + at, size_t(header));
    const size_t last = at + size_t(header) + bytes - 8;
    text[last + 4] = char(text[last + 4] + 1);  // + 2^32
    write_text(dir + "last_offset.vtu", text);
    require_invalid(
        [&] { read_step(series_of("last_offset.vtu"), 0, {}); },
        {"last_offset.vtu", "DataArray 'offsets'", "its last offset is", "the connectivity holds"});
  }
  SECTION("inline compressed blocks larger than the data present") {
    std::string text = good_binary;
    const size_t tag = text.find("Name=\"connectivity\"");
    const size_t at = text.find_first_not_of(" \n", text.find('>', tag) + 1);
    const size_t end = text.find('<', at);
    text.erase(at + (end - at) / 2, (end - at) / 2 - 20);  // cut the data after its header
    write_text(dir + "short_inline.vtu", text);
    require_invalid(
        [&] { read_step(series_of("short_inline.vtu"), 0, {}); },
        {"short_inline.vtu", "DataArray 'connectivity'", "compressed blocks need more"});
  }
  SECTION("truncated raw appended data") {
    write_text(dir + "cut.vtu", good_raw.substr(0, good_raw.size() - 300));
    require_invalid([&] { read_step(series_of("cut.vtu"), 0, {}); }, {"cut.vtu", "truncated"});
  }
  SECTION("the wrong dataset type") {
    vtkNew<vtkXMLImageDataWriter> writer;
    const double origin[3] = {0, 0, 0};
    auto image = make_patch(origin, 1.0, 2);
    writer->SetInputData(image);
    writer->SetFileName((dir + "image.vtu").c_str());
    REQUIRE(writer->Write() == 1);
    require_invalid([&] { read_step(series_of("image.vtu"), 0, {}); },
                    {"image.vtu", "dataset type 'ImageData'", "'UnstructuredGrid'"});
  }
  SECTION("non-finite values") {
    auto bad = make_cells();
    vtkDataArray* velocity = bad->GetPointData()->GetArray("velocity");
    velocity->SetComponent(3, 1, std::nan(""));
    write_vtu(bad, dir + "nan.vtu");
    require_invalid([&] { read_step(series_of("nan.vtu"), 0, {}); },
                    {"nan.vtu", "'velocity'", "non-finite", "tuples 3"});
  }
  SECTION("an empty block") {
    vtkNew<vtkUnstructuredGrid> empty;
    vtkNew<vtkPoints> points;
    empty->SetPoints(points);
    write_vtu(empty, dir + "empty.vtu");
    require_invalid([&] { read_step(series_of("empty.vtu"), 0, {}); },
                    {"empty.vtu", "empty near-body block"});
  }
  SECTION("blocks of one step with different arrays") {
    auto other = make_cells();
    other->GetPointData()->RemoveArray("pressure");
    write_vtu(other, dir + "other.vtu");
    write_pvd(dir + "s.pvd", {{0, 0, "good.vtu", ""}, {0, 1, "other.vtu", ""}});
    require_invalid([&] { read_step(open_series(dir + "s.pvd"), 0, {}); },
                    {"other.vtu", "part1", "same fields"});
  }
  SECTION("a step whose arrays differ from step 0") {
    auto other = make_cells();
    other->GetPointData()->RemoveArray("pressure");
    write_vtu(other, dir + "other.vtu");
    write_pvd(dir + "s.pvd", {{0, 0, "good.vtu", ""}, {1, 0, "other.vtu", ""}});
    const Series series = open_series(dir + "s.pvd");
    CHECK(read_step(series, 0, {}).blocks.size() == 1);
    require_invalid([&] { read_step(series, 1, {}); }, {"other.vtu", "differ from step 0"});
  }
  SECTION("a vertex index out of range") {
    std::string text = read_text(dir + "good.vtu");
    auto ascii = make_cells();
    write_vtu(ascii, dir + "ascii.vtu", Mode::ascii);
    text = read_text(dir + "ascii.vtu");
    const size_t conn = text.find("Name=\"connectivity\"");
    REQUIRE(conn != std::string::npos);
    const size_t first = text.find_first_of("0123456789", text.find('>', conn) + 1);
    text.replace(first, 1, "97");
    write_text(dir + "range.vtu", text);
    require_invalid([&] { read_step(series_of("range.vtu"), 0, {}); },
                    {"range.vtu", "vertex index outside"});
  }
}

TEST_CASE("bad AMR files are refused naming the file", "[vtk_import]") {
  const std::string dir = scratch_dir("bad_amr");
  write_vthb(dir + "amr.vthb");
  write_pvd(dir + "s.pvd", {{0, 0, "amr.vthb", ""}});
  const Series series = open_series(dir + "s.pvd");
  CHECK(read_step(series, 0, {}).amr.patches.size() == 2);
  const std::string patch = dir + "amr/amr_1.vti";
  REQUIRE(fs::exists(patch));

  SECTION("a missing patch file") {
    fs::remove(patch);
    require_invalid([&] { read_step(series, 0, {}); }, {"amr_1.vti", "cannot open"});
  }
  SECTION("a truncated patch") {
    const std::string text = read_text(patch);
    write_text(patch, text.substr(0, text.size() - 40));
    require_invalid([&] { read_step(series, 0, {}); }, {"amr_1.vti", "truncated"});
  }
  SECTION("a box that disagrees with its patch") {
    std::string text = read_text(dir + "amr.vthb");
    const size_t at = text.find("amr_box=\"2 5 2 5 2 5\"");
    REQUIRE(at != std::string::npos);
    text.replace(at, 21, "amr_box=\"2 7 2 5 2 5\"");
    write_text(dir + "amr.vthb", text);
    require_invalid([&] { read_step(series, 0, {}); }, {"amr_1.vti", "amr_box", "6x4x4 cells"});
  }
  SECTION("a box beyond the bounds of an index (a double cast to int32 unchecked before)") {
    for (const std::string box : {"2 5e20 2 5 2 5", "2 5.5 2 5 2 5", "0 16777215 0 16777215 0 9"}) {
      std::string text = read_text(dir + "amr.vthb");
      const size_t at = text.find("amr_box=\"2 5 2 5 2 5\"");
      REQUIRE(at != std::string::npos);
      text.replace(at, 21, "amr_box=\"" + box + "\"");
      write_text(dir + "amr.vthb", text);
      require_invalid([&] { read_step(series, 0, {}); }, {"amr.vthb", "amr_box of level 1"});
      write_vthb(dir + "amr.vthb");
    }
  }
  SECTION("a level that is not an integer (fuzzing found std::stoi's exception escaping)") {
    for (const std::string level : {"x", "99999999999999999999", "1.5"}) {
      std::string text = read_text(dir + "amr.vthb");
      const size_t at = text.find("level=\"1\"");
      REQUIRE(at != std::string::npos);
      text.replace(at, 9, "level=\"" + level + "\"");
      write_text(dir + "amr.vthb", text);
      require_invalid([&] { read_step(series, 0, {}); }, {"amr.vthb", "level='" + level + "'"});
      write_vthb(dir + "amr.vthb");
    }
  }
  SECTION("a non-finite value in a patch") {
    const double origin[3] = {-1, 1, 1};
    auto grid = make_patch(origin, 0.5, 4);
    grid->GetCellData()->GetArray("density")->SetComponent(7, 0, INFINITY);
    vtkNew<vtkXMLImageDataWriter> writer;
    writer->SetInputData(grid);
    writer->SetFileName(patch.c_str());
    REQUIRE(writer->Write() == 1);
    require_invalid([&] { read_step(series, 0, {}); },
                    {"amr.vthb", "patch 1", "'density'", "non-finite", "tuples 7"});
  }
}
