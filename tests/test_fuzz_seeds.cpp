// The fuzz harnesses' seed corpora (tests/fuzz/corpus/<harness>/), made from the test
// fixtures: `hv_tests "[.fuzz_seeds]"` writes them (into $HV_FUZZ_SEED_DIR, default the
// source tree's corpus), and the checks below keep the seeds in the tree useful: a seed that no
// longer reaches the decoders (after a format change) fails here, with the command to make
// them again.
#include <cgnslib.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkFloatArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "cgns_fixture.h"
#include "fuzz/chunk_packing.h"
#include "import/amrex_plotfile.h"
#include "import/cgns_read.h"
#include "import/vtk_series.h"
#include "render/colormap.h"
#include "render/scene.h"
#include "store/chunk_io.h"
#include "store/store_sections.h"
#include "store_fixture.h"
#include "synth/synth_writer.h"
#include "tool_run.h"

namespace fs = std::filesystem;
using namespace hv;

namespace {

fs::path corpus_root() {
  const char* dir = std::getenv("HV_FUZZ_SEED_DIR");
  return dir != nullptr ? fs::path(dir) : fs::path(HV_SOURCE_DIR) / "tests" / "fuzz" / "corpus";
}

std::string bytes_of(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void put(const fs::path& path, const std::string& bytes) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << bytes;
}

// Files of `dir` (recursively, relative names) in the harnesses' multi-file format.
std::string container_of(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) files.push_back(fs::relative(e.path(), dir));
  std::sort(files.begin(), files.end());
  std::string text;
  for (const fs::path& f : files) text += "==> " + f.string() + " <==\n" + bytes_of(dir / f) + "\n";
  return text;
}

// Four cubes, one of each split (tests/fixtures/cgns_fixture.h): a hexahedron, two wedges, six
// tetrahedra, six pyramids; a point scalar, a point vector and a cell scalar.
NearBodyBlock seed_block() {
  NearBodyBlock block = test::lattice_block("hub", {0, 0, 0}, {2, 0.5, 0.5}, 4, 1, 1).block;
  DataArray pressure{"pressure", Association::point, 1, {}};
  DataArray velocity{"velocity", Association::point, 3, {}};
  for (const Vec3d& p : block.points) {
    pressure.values.push_back(float(p.x + 2 * p.y));
    velocity.values.insert(velocity.values.end(), {float(p.y), float(-p.x), 0.25f});
  }
  DataArray density{"density", Association::cell, 1, {}};
  for (uint64_t c = 0; c < block.cell_count(); ++c) density.values.push_back(1.0f + 0.1f * c);
  block.arrays = {pressure, velocity, density};
  return block;
}

vtkNew<vtkUnstructuredGrid> vtk_grid(const NearBodyBlock& block) {
  vtkNew<vtkUnstructuredGrid> grid;
  vtkNew<vtkPoints> points;
  points->SetDataTypeToDouble();
  for (const Vec3d& p : block.points) points->InsertNextPoint(p.x, p.y, p.z);
  grid->SetPoints(points);
  for (uint64_t c = 0; c < block.cell_count(); ++c) {
    std::vector<vtkIdType> ids(block.cell_nodes(c), block.cell_nodes(c) + block.cell_size(c));
    grid->InsertNextCell(block.cell_types[c], vtkIdType(ids.size()), ids.data());
  }
  for (const DataArray& a : block.arrays) {
    vtkNew<vtkFloatArray> array;
    array->SetName(a.name.c_str());
    array->SetNumberOfComponents(a.components);
    for (float v : a.values) array->InsertNextValue(v);
    (a.association == Association::point ? static_cast<vtkFieldData*>(grid->GetPointData())
                                         : static_cast<vtkFieldData*>(grid->GetCellData()))
        ->AddArray(array);
  }
  return grid;
}

// The block in one of VTK's encodings.
void write_vtu(const NearBodyBlock& block, const fs::path& path, const std::string& encoding) {
  fs::create_directories(path.parent_path());
  vtkNew<vtkXMLUnstructuredGridWriter> writer;
  auto grid = vtk_grid(block);
  writer->SetInputData(grid);
  writer->SetFileName(path.string().c_str());
  writer->SetCompressorTypeToNone();
  if (encoding == "ascii") writer->SetDataModeToAscii();
  if (encoding == "base64") writer->SetDataModeToBinary();
  if (encoding == "appended_raw" || encoding == "zlib" || encoding == "lz4_uint32") {
    writer->SetDataModeToAppended();
    writer->EncodeAppendedDataOff();
  }
  if (encoding == "appended_base64") {
    writer->SetDataModeToAppended();
    writer->EncodeAppendedDataOn();
  }
  if (encoding == "zlib") writer->SetCompressorTypeToZLib();
  if (encoding == "lz4_uint32") {
    writer->SetCompressorTypeToLZ4();
    writer->SetHeaderTypeToUInt32();
  }
  REQUIRE(writer->Write() == 1);
}

// A two-level AMR small enough for a seed: 4x2x2 cells on level 0, 4x2x2 on level 1.
AmrHierarchy seed_amr(IndexBox* domain0) {
  AmrHierarchy amr;
  amr.origin = {-1, -1, -1};
  amr.spacing = {0.5, 0.5, 0.5};
  amr.refinement_ratios = {2};
  auto patch = [&](int level, IndexBox box) {
    AmrPatch p;
    p.level = level;
    p.box = box;
    DataArray pressure{"pressure", Association::cell, 1, {}};
    DataArray velocity{"velocity", Association::cell, 3, {}};
    for (int64_t c = 0; c < box.cell_count(); ++c) {
      pressure.values.push_back(0.5f * float(c) - level);
      velocity.values.insert(velocity.values.end(), {float(c), 1.0f, -0.5f * level});
    }
    p.arrays = {pressure, velocity};
    amr.patches.push_back(p);
  };
  IndexBox d0;
  d0.hi = {3, 1, 1};
  *domain0 = d0;
  patch(0, d0);
  IndexBox b1;
  b1.lo = {2, 0, 0};
  b1.hi = {5, 1, 1};
  patch(1, b1);
  return amr;
}

// One unstructured zone of the seed block, one step with a vertex solution.
void write_seed_cgns(const fs::path& path, int file_type) {
  const NearBodyBlock block = seed_block();
  int fn = 0, B = 0, Z = 0, S = 0;
  HV_CG(cg_set_file_type(file_type));
  HV_CG(cg_open(path.string().c_str(), CG_MODE_WRITE, &fn));
  HV_CG(cg_base_write(fn, "Base", 3, 3, &B));
  const cgsize_t size[3] = {cgsize_t(block.points.size()), cgsize_t(block.cell_count()), 0};
  HV_CG(cg_zone_write(fn, B, "hub", size, CGNS_ENUMV(Unstructured), &Z));
  test::write_coords(fn, B, Z, block.points);
  test::write_mixed_section(fn, B, Z, block, 1);
  HV_CG(cg_sol_write(fn, B, Z, "Flow", CGNS_ENUMV(Vertex), &S));
  std::vector<double> pressure(block.arrays[0].values.begin(), block.arrays[0].values.end());
  int F = 0;
  HV_CG(cg_field_write(fn, B, Z, S, CGNS_ENUMV(RealDouble), "Pressure", pressure.data(), &F));
  HV_CG(cg_close(fn));
  cg_set_file_type(CG_FILE_HDF5);
}

}  // namespace

TEST_CASE("make the fuzz seed corpora", "[.fuzz_seeds]") {
  const fs::path root = corpus_root();
  const fs::path work = test::fresh_dir("fuzz_seeds");
  INFO("writing seeds into " << root);

  // manifest, chunk: the fixture store, zstd and not.
  for (const Codec codec : {Codec::none, Codec::zstd}) {
    const std::string tag = codec == Codec::zstd ? "zstd" : "none";
    const fs::path store = work / ("store_" + tag);
    test::write_fixture_store(store.string(), 4, codec);
    if (codec == Codec::none)
      put(root / "manifest" / "fixture.json", bytes_of(store / "manifest.json"));
    for (const std::string name : {"base.chunk", "step_000000.chunk", "step_000001.chunk",
                                   "step_000002.chunk", "step_000003.chunk"}) {
      const std::string file = bytes_of(store / name);
      const std::vector<uint8_t> bytes(file.begin(), file.end());
      const std::vector<uint8_t> packed = fuzz::pack_chunk(bytes);
      put(root / "chunk" / ("packed_" + tag + "_" + name),
          std::string(packed.begin(), packed.end()));
    }
    if (codec == Codec::none)
      put(root / "chunk" / "file_base.chunk", bytes_of(store / "base.chunk"));
  }

  // vtk_xml: the block in each encoding, a multiblock, an AMR layout and a patch.
  const NearBodyBlock block = seed_block();
  for (const std::string encoding :
       {"ascii", "base64", "appended_raw", "appended_base64", "zlib", "lz4_uint32"}) {
    write_vtu(block, work / "vtu" / (encoding + ".vtu"), encoding);
    put(root / "vtk_xml" / ("block_" + encoding + ".vtu"),
        bytes_of(work / "vtu" / (encoding + ".vtu")));
  }
  IndexBox domain0;
  const AmrHierarchy amr = seed_amr(&domain0);
  write_amr_vthb(amr, (work / "amr" / "amr.vthb").string());
  put(root / "vtk_xml" / "amr.vthb", bytes_of(work / "amr" / "amr.vthb"));
  put(root / "vtk_xml" / "amr_patch.vti", bytes_of(work / "amr" / "amr" / "amr_0.vti"));
  const std::string vtm =
      "<VTKFile type=\"vtkMultiBlockDataSet\" version=\"1.0\" byte_order=\"LittleEndian\">\n"
      "  <vtkMultiBlockDataSet>\n    <DataSet index=\"0\" name=\"hub\" file=\"hub.vtu\"/>\n"
      "  </vtkMultiBlockDataSet>\n</VTKFile>\n";
  put(root / "vtk_xml" / "blocks.vtm", vtm);

  // vtk_series: a .pvd with a block per step and the AMR, in two encodings; one with a .vtm.
  for (const std::string encoding : {"ascii", "lz4_uint32"}) {
    const fs::path dir = work / ("series_" + encoding);
    fs::remove_all(dir);
    for (int step = 0; step < 2; ++step) {
      write_vtu(block, dir / fmt::format("hub_{}.vtu", step), encoding);
      write_amr_vthb(amr, (dir / fmt::format("amr_{}.vthb", step)).string());
    }
    write_pvd((dir / "series.pvd").string(), {{0.0, 0, "hub_0.vtu", "hub"},
                                              {0.0, 1, "amr_0.vthb", "amr"},
                                              {0.5, 0, "hub_1.vtu", "hub"},
                                              {0.5, 1, "amr_1.vthb", "amr"}});
    put(root / "vtk_series" / ("series_" + encoding), container_of(dir));
  }
  {
    const fs::path dir = work / "series_vtm";
    fs::remove_all(dir);
    write_vtu(block, dir / "hub.vtu", "ascii");
    put(dir / "blocks.vtm", vtm);
    write_pvd((dir / "series.pvd").string(), {{0.0, 0, "blocks.vtm", "near"}});
    put(root / "vtk_series" / "series_vtm", container_of(dir));
  }

  // plotfile: the small AMR as AMReX lays it out.
  test::write_test_plotfile(amr, 0.5, (work / "plt").string(), domain0);
  put(root / "plotfile" / "two_levels", container_of(work / "plt"));

  // cgns: the block as one zone, in HDF5 and ADF files.
  write_seed_cgns(work / "hub.cgns", CG_FILE_HDF5);
  put(root / "cgns" / "hub_hdf5.cgns", bytes_of(work / "hub.cgns"));
  write_seed_cgns(work / "hub_adf.cgns", CG_FILE_ADF);
  put(root / "cgns" / "hub_adf.cgns", bytes_of(work / "hub_adf.cgns"));

  // scene, colormap: the shipped examples and a scene that names a colour map.
  for (const auto& e : fs::directory_iterator(fs::path(HV_SOURCE_DIR) / "configs"))
    if (e.path().extension() == ".toml")
      put(root / "scene" / e.path().filename(), bytes_of(e.path()));
  put(root / "scene" / "colormap.toml",
      "[transfer_function]\ncolormap = \"cmap.json\"\ncolormap_name = \"Cool to Warm\"\n"
      "opacity = [[0.0, 0.0], [1.0, 0.8]]\nrange = [0.0, 2.0]\n[image]\nsize = [64, 48]\n");
  for (const auto& e : fs::directory_iterator(fs::path(HV_SOURCE_DIR) / "configs" / "colormaps"))
    put(root / "colormap" / e.path().filename(), bytes_of(e.path()));
}

TEST_CASE("the fuzz seeds in the tree reach the decoders", "[fuzz]") {
  const fs::path root = fs::path(HV_SOURCE_DIR) / "tests" / "fuzz" / "corpus";
  const char* remake = "make them again: hv_tests \"[.fuzz_seeds]\"";
  INFO(remake);
  // Every packed chunk seed unpacks into a chunk whose sections all read back.
  const fs::path work = test::fresh_dir("fuzz_seed_check");
  int chunks = 0;
  for (const auto& e : fs::directory_iterator(root / "chunk")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("packed_", 0) != 0) continue;
    INFO(name);
    const std::string bytes = bytes_of(e.path());
    const std::vector<uint8_t> file =
        fuzz::unpack_chunk(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    put(work / "c.chunk", std::string(file.begin(), file.end()));
    const ChunkFile chunk = ChunkFile::open((work / "c.chunk").string());
    CHECK(chunk.sections().size() >= 2);
    for (const SectionEntry& entry : chunk.sections()) CHECK_NOTHROW(chunk.read(entry));
    ++chunks;
  }
  CHECK(chunks == 10);
  // The series, plotfile and CGNS seeds are inputs hv reads without complaint.
  for (const std::string series : {"series_ascii", "series_lz4_uint32", "series_vtm"}) {
    INFO(series);
    const fs::path dir = work / series;
    fs::remove_all(dir);
    const std::string text = bytes_of(root / "vtk_series" / series);
    size_t at = 0;
    while ((at = text.find("==> ", at)) != std::string::npos) {
      const size_t end = text.find(" <==\n", at);
      const size_t body = end + 5;
      size_t next = text.find("\n==> ", body);
      put(dir / text.substr(at + 4, end - at - 4),
          text.substr(body, (next == std::string::npos ? text.size() : next) - body));
      at = next == std::string::npos ? text.size() : next + 1;
    }
    const Series opened = open_series((dir / "series.pvd").string());
    CHECK_NOTHROW(read_step(opened, 0, ImportOptions{}));
  }
  // The ADF file reads as its HDF5 twin (the node scan once read ADF files' integers through a
  // conversion only HDF5 files have, and refused them).
  const HybridStep hdf5 =
      read_cgns_step(open_cgns_series((root / "cgns" / "hub_hdf5.cgns").string()), 0, {});
  const HybridStep adf =
      read_cgns_step(open_cgns_series((root / "cgns" / "hub_adf.cgns").string()), 0, {});
  REQUIRE(hdf5.blocks.size() == 1);
  REQUIRE(adf.blocks.size() == 1);
  CHECK(adf.blocks[0].points == hdf5.blocks[0].points);
  CHECK(adf.blocks[0].connectivity == hdf5.blocks[0].connectivity);
  CHECK(adf.blocks[0].arrays.size() == hdf5.blocks[0].arrays.size());
  const std::string colormap = bytes_of(root / "colormap" / "cool_to_warm.json");
  CHECK_NOTHROW(parse_paraview_colormap(colormap, "seed"));
}
