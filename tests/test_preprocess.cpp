// The preprocessor end to end on a tiny VTK series written here: two hexahedral blocks (one
// rotating rigidly, one static with a cell blanked at the last step) over a two-level AMR.
// The store must reproduce what preprocess_step computes from each imported step, bit for bit;
// an interrupted run (an injected failure, or a real SIGKILL of the tool) that is resumed must
// give the same files as an uninterrupted one.
#include <vtkAMRBox.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkOverlappingAMR.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUniformGrid.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUniformGridAMRWriter.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include <catch2/catch.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "import/vtk_series.h"
#include "import/vtk_source.h"
#include "store/store_reader.h"
#include "store_fixture.h"
#include "tool_run.h"

using namespace hv;
namespace fs = std::filesystem;

namespace {

constexpr int kSteps = 3;

double pressure_at(double x, double y, double z) {
  return 1.0 + x + 2 * y + 3 * z;
}

// 2x2x2 hexahedra of size 1 from `origin`, rotated by `angle` about z through the origin;
// cell `blanked` (if >= 0) left out.
void write_block(const std::string& path, Vec3d origin, double angle, int step, int blanked) {
  vtkNew<vtkPoints> points;
  const double c = std::cos(angle), s = std::sin(angle);
  vtkNew<vtkFloatArray> pressure, velocity, density;
  pressure->SetName("pressure");
  velocity->SetName("velocity");
  velocity->SetNumberOfComponents(3);
  density->SetName("density");
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) {
        const double x0 = origin.x + i, y0 = origin.y + j, z = origin.z + k;
        const double x = c * x0 - s * y0, y = s * x0 + c * y0;
        points->InsertNextPoint(x, y, z);
        pressure->InsertNextValue(float(pressure_at(x, y, z)));
        velocity->InsertNextTuple3(1.0, double(step), 0.5 * i);
      }
  vtkNew<vtkUnstructuredGrid> grid;
  grid->SetPoints(points);
  auto id = [](int i, int j, int k) { return vtkIdType(i + 3 * (j + 3 * k)); };
  int cell = 0;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 2; ++i, ++cell) {
        if (cell == blanked) continue;
        const vtkIdType hex[8] = {
            id(i, j, k),     id(i + 1, j, k),     id(i + 1, j + 1, k),     id(i, j + 1, k),
            id(i, j, k + 1), id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1), id(i, j + 1, k + 1)};
        grid->InsertNextCell(12, 8, hex);
        density->InsertNextValue(float(cell + step));
      }
  grid->GetPointData()->AddArray(pressure);
  grid->GetPointData()->AddArray(velocity);
  grid->GetCellData()->AddArray(density);
  vtkNew<vtkXMLUnstructuredGridWriter> writer;
  writer->SetFileName(path.c_str());
  writer->SetInputData(grid);
  REQUIRE(writer->Write() == 1);
}

vtkNew<vtkUniformGrid> make_patch(const double origin[3], double h, int cells, int step) {
  vtkNew<vtkUniformGrid> grid;
  grid->SetOrigin(origin[0], origin[1], origin[2]);
  grid->SetSpacing(h, h, h);
  grid->SetDimensions(cells + 1, cells + 1, cells + 1);
  vtkNew<vtkFloatArray> pressure, density;
  pressure->SetName("pressure");
  density->SetName("density");
  for (int k = 0; k <= cells; ++k)
    for (int j = 0; j <= cells; ++j)
      for (int i = 0; i <= cells; ++i)
        pressure->InsertNextValue(
            float(pressure_at(origin[0] + i * h, origin[1] + j * h, origin[2] + k * h)));
  for (int n = 0; n < cells * cells * cells; ++n) density->InsertNextValue(float(n % 7 + step));
  grid->GetPointData()->AddArray(pressure);
  grid->GetCellData()->AddArray(density);
  return grid;
}

// Level 0: one 8^3 patch of spacing 1 from (-4, -4, -2); level 1: a 4^3 patch of spacing 0.5.
void write_amr(const std::string& path, int step) {
  vtkNew<vtkOverlappingAMR> amr;
  const int blocks[2] = {1, 1};
  amr->Initialize(2, blocks);
  const double origin[3] = {-4, -4, -2};
  amr->SetOrigin(origin);
  amr->SetGridDescription(VTK_XYZ_GRID);
  const double h0[3] = {1, 1, 1}, h1[3] = {0.5, 0.5, 0.5};
  amr->SetSpacing(0, h0);
  amr->SetSpacing(1, h1);
  amr->SetRefinementRatio(0, 2);
  const int lo0[3] = {0, 0, 0}, hi0[3] = {7, 7, 7};
  const int lo1[3] = {8, 8, 4}, hi1[3] = {11, 11, 7};
  amr->SetAMRBox(0, 0, vtkAMRBox(lo0, hi0));
  amr->SetAMRBox(1, 0, vtkAMRBox(lo1, hi1));
  auto level0 = make_patch(origin, 1.0, 8, step);
  const double origin1[3] = {0, 0, 0};
  auto level1 = make_patch(origin1, 0.5, 4, step);
  amr->SetDataSet(0, 0, level0);
  amr->SetDataSet(1, 0, level1);
  vtkNew<vtkXMLUniformGridAMRWriter> writer;
  writer->SetFileName(path.c_str());
  writer->SetInputData(amr);
  REQUIRE(writer->Write() == 1);
}

// DIR/series.pvd with kSteps steps.
std::string write_series(const std::string& dir) {
  std::string pvd =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n";
  for (int s = 0; s < kSteps; ++s) {
    const std::string rotor = fmt::format("rotor_{}.vtu", s),
                      stator = fmt::format("stator_{}.vtu", s), amr = fmt::format("amr_{}.vthb", s);
    write_block(dir + "/" + rotor, Vec3d(-1, -1, 0), 0.25 * s, s, -1);
    write_block(dir + "/" + stator, Vec3d(1.5, -1, -1.5), 0.0, s, s == 2 ? 3 : -1);
    write_amr(dir + "/" + amr, s);
    const double time = 0.5 * s;
    pvd += fmt::format("<DataSet timestep=\"{}\" part=\"0\" name=\"rotor\" file=\"{}\"/>\n", time,
                       rotor);
    pvd += fmt::format("<DataSet timestep=\"{}\" part=\"1\" name=\"stator\" file=\"{}\"/>\n", time,
                       stator);
    pvd += fmt::format("<DataSet timestep=\"{}\" part=\"2\" file=\"{}\"/>\n", time, amr);
  }
  pvd += "</Collection>\n</VTKFile>\n";
  std::ofstream(dir + "/series.pvd") << pvd;
  return dir + "/series.pvd";
}

PreprocessOptions options_for(const std::string& series, const std::string& out) {
  PreprocessOptions o;
  o.series_path = series;
  o.output = out;
  o.import.magnitudes = {"velocity"};
  o.settings.kd_leaf_cells = 4;
  o.codec = Codec::zstd;
  return o;
}

std::string file_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Every file of two stores, byte for byte.
void require_same_store(const std::string& a, const std::string& b) {
  std::vector<std::string> names_a, names_b;
  for (const auto& e : fs::directory_iterator(a)) names_a.push_back(e.path().filename().string());
  for (const auto& e : fs::directory_iterator(b)) names_b.push_back(e.path().filename().string());
  std::sort(names_a.begin(), names_a.end());
  std::sort(names_b.begin(), names_b.end());
  REQUIRE(names_a == names_b);
  for (const std::string& name : names_a) {
    INFO(name);
    CHECK(file_text(fs::path(a) / name) == file_text(fs::path(b) / name));
  }
}

template <typename T>
bool same_bytes(const std::vector<T>& x, const std::vector<T>& y) {
  return x.size() == y.size() && std::memcmp(x.data(), y.data(), x.size() * sizeof(T)) == 0;
}

using hv::test::ToolRun;

// hv-preprocess with `env` (VAR=value assignments) in its environment.
ToolRun run_tool(const std::string& env, const std::string& args) {
  return hv::test::run_tool("hv-preprocess", args, env);
}

}  // namespace

TEST_CASE("the store reproduces every preprocessed step bit for bit", "[preprocess]") {
  hv::test::TempDir dir("preprocess_roundtrip");
  const std::string series_path = write_series(dir.str());
  const PreprocessOptions options = options_for(series_path, dir.str("run.hvs"));
  const PreprocessReport report = preprocess_series(options);
  CHECK(report.steps == kSteps);
  CHECK(report.steps_written == kSteps);
  CHECK(report.counters.cell_to_point_arrays == kSteps * 2);  // density, in both blocks
  CHECK(report.section_bytes[uint32_t(SectionKind::values)] > 0);

  const StoreReader reader = StoreReader::open(dir.str("run.hvs"));
  const Manifest& m = reader.manifest();
  REQUIRE(m.variables.size() == 3);
  CHECK(m.variable_index("pressure") >= 0);
  CHECK(m.variable_index("density") >= 0);
  CHECK(m.variable_index("velocity_magnitude") >= 0);
  CHECK(m.blocks.size() == 2);
  CHECK(m.blocks[0].cells == 8);
  CHECK(m.amr_levels == 2);
  CHECK(m.steps[2].time == 1.0);
  CHECK(reader.verify().empty());

  // The same steps computed directly from the imported data.
  const Series series = open_series(series_path);
  ImportOptions import = options.import;
  StepSettings settings = options.settings;
  settings.variables = select_variables(series, import);
  for (const PreprocessVariable& v : settings.variables) import.fields.push_back(v.name);
  StepProduct base;
  for (int s = 0; s < kSteps; ++s) {
    INFO("step " << s);
    const HybridStep imported = read_step(series, size_t(s), import);
    StepProduct direct =
        preprocess_step(imported, settings, s == 0 ? nullptr : &base, "test", nullptr);
    direct.step = s;
    if (s == 0) base = direct;
    for (size_t v = 0; v < m.variables.size(); ++v) {
      const std::string& field = m.variables[v].name;
      INFO(field);
      const StepArrays expected = unpack(assemble_host_step(direct, v, field, true, true));
      const StepArrays read = unpack(reader.read_step(size_t(s), {field, true, true}));
      CHECK(same_bytes(read.vertices, expected.vertices));
      CHECK(same_bytes(read.tets, expected.tets));
      CHECK(same_bytes(read.neighbors, expected.neighbors));
      CHECK(same_bytes(read.tet_block, expected.tet_block));
      CHECK(same_bytes(read.vertex_values, expected.vertex_values));
      CHECK(same_bytes(read.vertex_gradients, expected.vertex_gradients));
      CHECK(same_bytes(read.boundary, expected.boundary));
      CHECK(same_bytes(read.patches, expected.patches));
      CHECK(same_bytes(read.amr_values, expected.amr_values));
      CHECK(same_bytes(read.kd_nodes, expected.kd_nodes));
      CHECK(read.value_min == expected.value_min);
      CHECK(read.value_max == expected.value_max);
      CHECK(read.time == 0.5 * s);
      CHECK(!read.kd_nodes.empty());
      CHECK(!read.patches.empty());
    }
    // The rotor is a transform of step 0, the stator unchanged in place; blanking removes
    // tets and is stored as a delta.
    const StepSummary summary = reader.read_summary(size_t(s));
    REQUIRE(summary.blocks.size() == 2);
    CHECK(summary.blocks[0].position_mode == (s == 0 ? PositionMode::same : PositionMode::rigid));
    CHECK(summary.blocks[1].position_mode == PositionMode::same);
    CHECK(summary.blocks[1].topology_mode == TopologyMode::delta);
    CHECK((summary.blocks[1].removed_tets > 0) == (s == 2));
    CHECK(summary.blocks[1].added_tets == 0);
  }

  // Gradients of the linear pressure are exact (to float rounding) at every vertex.
  const StepArrays step1 = unpack(reader.read_step(1, {"pressure", true, false}));
  for (size_t i = 0; i < step1.vertex_gradients.size(); ++i) {
    CHECK(step1.vertex_gradients[i].x == Approx(1.0).margin(1e-3));
    CHECK(step1.vertex_gradients[i].y == Approx(2.0).margin(1e-3));
    CHECK(step1.vertex_gradients[i].z == Approx(3.0).margin(1e-3));
  }
  // The rotor's positions are the rotated source points to float precision.
  const double c = std::cos(0.25), s = std::sin(0.25);
  const Vec3f corner = step1.vertices[26];  // rotor point (2, 2, 2) before the shift by (-1, -1)
  CHECK(corner.x == Approx(c * 1 - s * 1).margin(1e-5));
  CHECK(corner.y == Approx(s * 1 + c * 1).margin(1e-5));
}

TEST_CASE("an interrupted preprocess resumed gives the uninterrupted store", "[preprocess]") {
  hv::test::TempDir dir("preprocess_resume");
  const std::string series = write_series(dir.str());
  preprocess_series(options_for(series, dir.str("whole.hvs")));

  PreprocessOptions broken = options_for(series, dir.str("part.hvs"));
  broken.after_chunk = [](uint64_t written) {
    if (written == 2) fail(ExitCode::runtime, "injected failure after {} chunks", written);
  };
  CHECK_THROWS_WITH(preprocess_series(broken), Catch::Contains("injected failure"));
  CHECK(!fs::exists(dir.str("part.hvs/manifest.json")));
  CHECK(fs::exists(dir.str("part.hvs/step_000001.chunk")));
  for (const auto& e : fs::directory_iterator(dir.str("part.hvs"))) {
    CHECK(!hv::parse_temporary_name(e.path().filename().string()));
  }
  CHECK_THROWS_AS(StoreReader::open(dir.str("part.hvs")), Error);

  // Without --resume or --force the unfinished store is refused.
  try {
    preprocess_series(options_for(series, dir.str("part.hvs")));
    FAIL("an existing store was overwritten");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::usage);
  }

  PreprocessOptions resume = options_for(series, dir.str("part.hvs"));
  resume.mode = StoreOpenMode::resume;
  const PreprocessReport report = preprocess_series(resume);
  // Steps 0 and 1 were finished before the failure (step 2 may have been in flight and
  // finished too): they verify and are kept, base.chunk too.
  CHECK(report.steps_kept >= 2);
  CHECK(report.steps_kept + report.steps_written == kSteps);
  require_same_store(dir.str("whole.hvs"), dir.str("part.hvs"));

  // A complete store resumed is left as it is.
  const auto base_time = fs::last_write_time(dir.str("part.hvs/base.chunk"));
  const auto manifest_time = fs::last_write_time(dir.str("part.hvs/manifest.json"));
  const PreprocessReport again = preprocess_series(resume);
  CHECK(again.steps_kept == kSteps);
  CHECK(again.steps_written == 0);
  CHECK(fs::last_write_time(dir.str("part.hvs/base.chunk")) == base_time);
  CHECK(fs::last_write_time(dir.str("part.hvs/manifest.json")) == manifest_time);

  // Other settings: a complete store is refused, not rewritten; an unfinished one reuses no
  // chunk.
  PreprocessOptions other = options_for(series, dir.str("part.hvs"));
  other.mode = StoreOpenMode::resume;
  other.settings.kd_leaf_cells = 8;
  try {
    preprocess_series(other);
    FAIL("a store of other settings was resumed");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::usage);
    CHECK_THAT(e.what(), Catch::Contains("other settings") && Catch::Contains("--force"));
  }
  require_same_store(dir.str("whole.hvs"), dir.str("part.hvs"));
  fs::remove(dir.str("part.hvs/manifest.json"));
  CHECK(preprocess_series(other).steps_kept == 0);
}

TEST_CASE("hv-preprocess: killed, resumed, refused, bad input", "[preprocess][apps]") {
  hv::test::TempDir dir("preprocess_tool");
  const std::string series = write_series(dir.str());
  const std::string common = " --magnitudes velocity --kd-leaf-cells 4 --compress zstd -q";
  const ToolRun whole = run_tool("", series + " -o " + dir.str("whole.hvs") + common);
  REQUIRE(whole.code == 0);

  const std::string part = dir.str("part.hvs");
  const ToolRun killed = run_tool("HV_TEST_KILL_AFTER_CHUNKS=2", series + " -o " + part + common);
  CHECK(killed.code != 0);
  CHECK(!fs::exists(part + "/manifest.json"));

  const ToolRun refused = run_tool("", series + " -o " + part + common);
  CHECK(refused.code == 2);
  CHECK(refused.output.find("--resume") != std::string::npos);

  const ToolRun resumed = run_tool("", series + " -o " + part + common + " --resume");
  CHECK(resumed.code == 0);
  require_same_store(dir.str("whole.hvs"), part);

  const ToolRun forced = run_tool("", series + " -o " + part + common + " --force --steps 0,2");
  CHECK(forced.code == 0);
  CHECK(StoreReader::open(part).step_count() == 2);

  // Without gradients: no gradient section, and hv-render refuses shading with the reason.
  const std::string lean = dir.str("lean.hvs");
  REQUIRE(run_tool("", series + " -o " + lean + common + " --no-gradients").code == 0);
  CHECK(StoreReader::open(lean).manifest().settings["gradients"] == false);
  CHECK(StoreReader::open(lean).read_product(1).variables[0].vertex_gradients.empty());
  CHECK(
      StoreReader::open(dir.str("whole.hvs")).read_product(1).variables[0].vertex_gradients.size() >
      0);
  const ToolRun shaded = hv::test::run_tool(
      "hv-render", lean + " --size 8x8 --progress never -o " + dir.str("f.%02d.png"));
  CHECK(shaded.code == 2);
  CHECK_THAT(shaded.output, Catch::Contains("no gradients") && Catch::Contains("enabled = false"));
  {
    std::ofstream scene(dir.str("flat.toml"));
    scene << "[lighting]\nenabled = false\n";
  }
  const ToolRun flat = hv::test::run_tool("hv-render", lean + " --scene " + dir.str("flat.toml") +
                                                           " --size 8x8 --frames 0 --progress "
                                                           "never -o " +
                                                           dir.str("f.%02d.png"));
  INFO(flat.output);
  CHECK(flat.code == 0);

  const ToolRun listed = run_tool("", series + " --list-fields");
  CHECK(listed.code == 0);
  CHECK(listed.output.find("velocity") != std::string::npos);
  CHECK(listed.output.find("density") != std::string::npos);

  const ToolRun bad_field = run_tool("", series + " -o " + dir.str("x.hvs") + " --fields nope");
  CHECK(bad_field.code == 2);
  CHECK(!fs::exists(dir.str("x.hvs")));

  // A damaged block file: exit 3 naming it, nothing left behind.
  {
    const std::string text = file_text(dir.str("stator_0.vtu"));
    std::ofstream(dir.str("stator_0.vtu"), std::ios::binary) << text.substr(0, text.size() / 2);
  }
  const ToolRun bad = run_tool("", series + " -o " + dir.str("bad.hvs"));
  CHECK(bad.code == 3);
  CHECK(bad.output.find("stator_0.vtu") != std::string::npos);
  CHECK(!fs::exists(dir.str("bad.hvs")));
}
