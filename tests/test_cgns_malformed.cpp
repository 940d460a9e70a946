// Malformed CGNS files and plotfiles (truncated, counts that disagree, missing nodes,
// unsupported elements) written here and given to hv-preprocess: every one exits 3 with a
// message naming the file and the node, and none crashes it.
#include <cgns_io.h>
#include <cgnslib.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <catch2/catch.hpp>

#include "cgns_fixture.h"
#include "tool_run.h"

namespace fs = std::filesystem;
using namespace hv;

namespace {

// A zone "Box" of two hexahedra (12 vertices) in one HEXA_8 section "Hexa"; `extra` adds to
// it before the file is closed (fn, B, Z).
std::string write_box(const std::string& path, const std::function<void(int, int, int)>& extra = {},
                      cgsize_t declared_cells = 2, bool coordinates = true, bool field = true) {
  int fn = 0, B = 0, Z = 0, S = 0;
  HV_CG(cg_open(path.c_str(), CG_MODE_WRITE, &fn));
  HV_CG(cg_base_write(fn, "Base", 3, 3, &B));
  std::vector<Vec3d> points;
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 2; ++j)
      for (int i = 0; i < 3; ++i) points.push_back({double(i), double(j), double(k)});
  const cgsize_t size[3] = {12, declared_cells, 0};
  HV_CG(cg_zone_write(fn, B, "Box", size, CGNS_ENUMV(Unstructured), &Z));
  if (coordinates) test::write_coords(fn, B, Z, points);
  auto v = [](int i, int j, int k) { return cgsize_t(1 + i + 3 * (j + 2 * k)); };
  std::vector<cgsize_t> hexes;
  for (int i = 0; i < 2; ++i)
    for (cgsize_t id : {v(i, 0, 0), v(i + 1, 0, 0), v(i + 1, 1, 0), v(i, 1, 0), v(i, 0, 1),
                        v(i + 1, 0, 1), v(i + 1, 1, 1), v(i, 1, 1)})
      hexes.push_back(id);
  HV_CG(cg_section_write(fn, B, Z, "Hexa", CGNS_ENUMV(HEXA_8), 1, 2, 0, hexes.data(), &S));
  if (field) {  // a vertex field "p", so that a run gets as far as reading the mesh
    int F = 0;
    std::vector<float> p(12, 1.0f);
    HV_CG(cg_sol_write(fn, B, Z, "Flow", CGNS_ENUMV(Vertex), &S));
    HV_CG(cg_field_write(fn, B, Z, S, CGNS_ENUMV(RealSingle), "p", p.data(), &F));
  }
  if (extra) extra(fn, B, Z);
  HV_CG(cg_close(fn));
  return path;
}

// Replaces the data node at `node` (absolute path) by one of `count` I4 values, through the
// CGNS library's node-level interface: what a buggy writer or a damaged file leaves behind.
void resize_node(const std::string& path, const std::string& node, cgsize_t count) {
  int cgio = 0;
  REQUIRE(cgio_open_file(path.c_str(), CGIO_MODE_MODIFY, CGIO_FILE_NONE, &cgio) == CG_OK);
  double root = 0, id = 0, parent = 0;
  REQUIRE(cgio_get_root_id(cgio, &root) == CG_OK);
  REQUIRE(cgio_get_node_id(cgio, root, node.c_str(), &id) == CG_OK);
  const std::string parent_path = node.substr(0, node.rfind('/'));
  const std::string name = node.substr(node.rfind('/') + 1);
  REQUIRE(cgio_get_node_id(cgio, root, parent_path.c_str(), &parent) == CG_OK);
  char data_type[CGIO_MAX_DATATYPE_LENGTH + 1] = {};
  REQUIRE(cgio_get_data_type(cgio, id, data_type) == CG_OK);
  REQUIRE(cgio_delete_node(cgio, parent, id) == CG_OK);
  const std::string type(data_type);
  std::vector<double> zeros(size_t(count) + 1, 0.0);  // large enough for R8, I8, I4 and R4
  const cgsize_t dims[1] = {count};
  REQUIRE(cgio_new_node(cgio, parent, name.c_str(), "DataArray_t", type.c_str(), 1, dims,
                        zeros.data(), &id) == CG_OK);
  REQUIRE(cgio_close_file(cgio) == CG_OK);
}

// Sets the character data of the node at `node` to `text`.
void set_text_node(const std::string& path, const std::string& node, const std::string& text) {
  int cgio = 0;
  REQUIRE(cgio_open_file(path.c_str(), CGIO_MODE_MODIFY, CGIO_FILE_NONE, &cgio) == CG_OK);
  double root = 0, id = 0;
  REQUIRE(cgio_get_root_id(cgio, &root) == CG_OK);
  REQUIRE(cgio_get_node_id(cgio, root, node.c_str(), &id) == CG_OK);
  const cgsize_t dims[1] = {cgsize_t(text.size())};
  REQUIRE(cgio_set_dimensions(cgio, id, "C1", 1, dims) == CG_OK);
  REQUIRE(cgio_write_all_data(cgio, id, text.data()) == CG_OK);
  REQUIRE(cgio_close_file(cgio) == CG_OK);
}

struct Case {
  std::string name;
  std::string file;
  std::vector<std::string> expected;  // in the message besides the file name
  std::string args;                   // more hv-preprocess arguments
};

void expect_invalid(const Case& c, const std::string& out_dir) {
  INFO("case " << c.name);
  const test::ToolRun run =
      test::run_tool("hv-preprocess", c.file + " " + c.args + " -o " + out_dir + "/" + c.name +
                                          ".hvs --progress never");
  INFO(run.output);
  CHECK(run.code == 3);
  if (c.args.empty()) CHECK_THAT(run.output, Catch::Contains(c.file));  // else `expected` names it
  for (const std::string& e : c.expected) CHECK_THAT(run.output, Catch::Contains(e));
  CHECK_FALSE(fs::exists(out_dir + "/" + c.name + ".hvs/manifest.json"));
}

}  // namespace

TEST_CASE("malformed CGNS files exit 3 naming the file and the node", "[cgns][cgns_malformed]") {
  const std::string dir = test::fresh_dir("cgns_malformed").string();
  std::vector<Case> cases;

  // A well-formed file first, so that the cases below fail for their defect alone.
  const std::string good = write_box(dir + "/good.cgns");
  const test::ToolRun ok =
      test::run_tool("hv-preprocess", good + " -o " + dir + "/good.hvs --progress never");
  INFO(ok.output);
  REQUIRE(ok.code == 0);

  {
    const test::SeriesFixture fixture = test::write_series_fixture(dir + "/series_src", 2);
    const std::string truncated = dir + "/truncated.cgns";
    std::ifstream in(fixture.cgns, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    std::ofstream(truncated, std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    cases.push_back({"truncated", truncated, {"truncated"}, ""});
  }
  {
    const std::string text = dir + "/text.cgns";
    std::ofstream(text) << "this is not a CGNS file\n";
    cases.push_back({"not_cgns", text, {"not a CGNS file"}, ""});
  }
  cases.push_back({"ngon",
                   write_box(dir + "/ngon.cgns",
                             [](int fn, int B, int Z) {
                               // Two quadrilateral faces as NGON_n (after the hexahedra).
                               const cgsize_t faces[8] = {1, 2, 5, 4, 2, 3, 6, 5};
                               const cgsize_t offsets[3] = {0, 4, 8};
                               int S = 0;
                               HV_CG(cg_poly_section_write(fn, B, Z, "Faces", CGNS_ENUMV(NGON_n), 3,
                                                           4, 0, faces, offsets, &S));
                             }),
                   {"/Base/Box/Faces", "NGON_n", "not supported"},
                   ""});
  {
    auto quadratic = [](int fn, int B, int Z) {
      // One TETRA_10 on existing vertices (mid-nodes reuse vertices: only the type matters).
      const cgsize_t tet[10] = {1, 2, 4, 7, 1, 2, 4, 7, 8, 10};
      int S = 0;
      HV_CG(cg_section_write(fn, B, Z, "Quadratic", CGNS_ENUMV(TETRA_10), 3, 3, 0, tet, &S));
    };
    cases.push_back({"tetra10",
                     write_box(dir + "/tetra10.cgns", quadratic, 3),
                     {"/Base/Box/Quadratic", "TETRA_10", "higher-order"},
                     ""});
    // With --skip-unsupported-cells the higher-order element is dropped: then only the
    // missing fields stop the run.
    const test::ToolRun skip = test::run_tool(
        "hv-preprocess", dir + "/tetra10.cgns --skip-unsupported-cells --list-fields");
    INFO(skip.output);
    CHECK(skip.code == 0);
  }
  cases.push_back({"cell_count",
                   write_box(dir + "/cell_count.cgns", {}, 3),
                   {"/Base/Box", "declares 3 cells", "counts disagree"},
                   ""});
  cases.push_back({"no_coordinates",
                   write_box(dir + "/no_coordinates.cgns", {}, 2, false),
                   {"/Base/Box/GridCoordinates", "missing"},
                   ""});
  {
    // A solution at the face centres (the library writes those only for structured zones,
    // so the location is set at the node level).
    const std::string path = write_box(dir + "/face_center.cgns", [](int fn, int B, int Z) {
      int S = 0;
      HV_CG(cg_sol_write(fn, B, Z, "Faces", CGNS_ENUMV(CellCenter), &S));
    });
    set_text_node(path, "/Base/Box/Faces/GridLocation", "FaceCenter");
    cases.push_back({"face_center", path, {"/Base/Box/Faces", "FaceCenter"}, ""});
  }
  {
    // Two steps, and the pointer of the second names a solution the zone does not have.
    const std::string path = write_box(dir + "/missing_solution.cgns", [](int fn, int B, int Z) {
      int S = 0, F = 0;
      std::vector<float> p(12, 1.0f);
      HV_CG(cg_sol_write(fn, B, Z, "Sol0", CGNS_ENUMV(Vertex), &S));
      HV_CG(cg_field_write(fn, B, Z, S, CGNS_ENUMV(RealSingle), "p", p.data(), &F));
      HV_CG(cg_biter_write(fn, B, "TimeIterValues", 2));
      HV_CG(cg_goto(fn, B, "BaseIterativeData_t", 1, "end"));
      const double times[2] = {0, 1};
      const cgsize_t n[1] = {2};
      HV_CG(cg_array_write("TimeValues", CGNS_ENUMV(RealDouble), 1, n, times));
      HV_CG(cg_ziter_write(fn, B, Z, "ZoneIterativeData"));
      HV_CG(cg_goto(fn, B, "Zone_t", Z, "ZoneIterativeData_t", 1, "end"));
      test::write_pointers("FlowSolutionPointers", {"Sol0", "Sol1"});
    });
    cases.push_back(
        {"missing_solution",
         path,
         {"/Base/Box/ZoneIterativeData/FlowSolutionPointers", "Sol1", "missing solution"},
         ""});
  }
  cases.push_back(
      {"no_pointers",
       write_box(dir + "/no_pointers.cgns",
                 [](int fn, int B, int Z) {
                   int S = 0;
                   HV_CG(cg_sol_write(fn, B, Z, "Sol0", CGNS_ENUMV(Vertex), &S));
                   HV_CG(cg_sol_write(fn, B, Z, "Sol1", CGNS_ENUMV(Vertex), &S));
                   HV_CG(cg_biter_write(fn, B, "TimeIterValues", 2));
                   HV_CG(cg_goto(fn, B, "BaseIterativeData_t", 1, "end"));
                   const double times[2] = {0, 1};
                   const cgsize_t n[1] = {2};
                   HV_CG(cg_array_write("TimeValues", CGNS_ENUMV(RealDouble), 1, n, times));
                 }),
       {"/Base/Box", "FlowSolutionPointers"},
       ""});
  cases.push_back(
      {"time_count",
       write_box(dir + "/time_count.cgns",
                 [](int fn, int B, int) {
                   HV_CG(cg_biter_write(fn, B, "TimeIterValues", 2));
                   HV_CG(cg_goto(fn, B, "BaseIterativeData_t", 1, "end"));
                   const double times[3] = {0, 1, 2};
                   const cgsize_t n[1] = {3};
                   HV_CG(cg_array_write("TimeValues", CGNS_ENUMV(RealDouble), 1, n, times));
                 }),
       {"/Base/TimeIterValues/TimeValues", "3 values where 2"},
       ""});
  {
    // Counts that disagree inside the element data itself, left by a damaged file.
    const std::string short_connectivity = write_box(dir + "/short_connectivity.cgns");
    resize_node(short_connectivity, "/Base/Box/Hexa/ElementConnectivity", 15);
    cases.push_back({"short_connectivity", short_connectivity, {"/Base/Box/Hexa", "15"}, ""});
    const std::string offsets = dir + "/offsets.cgns";
    {
      int fn = 0, B = 0, Z = 0;
      HV_CG(cg_open(offsets.c_str(), CG_MODE_WRITE, &fn));
      HV_CG(cg_base_write(fn, "Base", 3, 3, &B));
      const test::LatticeBlock lattice = test::lattice_block("Box", {0, 0, 0}, {2, 1, 1}, 2, 1, 1);
      const cgsize_t size[3] = {cgsize_t(lattice.block.points.size()),
                                cgsize_t(lattice.block.cell_count()), 0};
      HV_CG(cg_zone_write(fn, B, "Box", size, CGNS_ENUMV(Unstructured), &Z));
      test::write_coords(fn, B, Z, lattice.block.points);
      test::write_mixed_section(fn, B, Z, lattice.block, 1);
      int S = 0, F = 0;
      std::vector<float> p(lattice.block.points.size(), 1.0f);
      HV_CG(cg_sol_write(fn, B, Z, "Flow", CGNS_ENUMV(Vertex), &S));
      HV_CG(cg_field_write(fn, B, Z, S, CGNS_ENUMV(RealSingle), "p", p.data(), &F));
      HV_CG(cg_close(fn));
    }
    // An offset array far longer than the range: the library would copy all of it.
    resize_node(offsets, "/Base/Box/Mixed/ElementStartOffset", 1000);
    cases.push_back({"offsets", offsets, {"/Base/Box/Mixed"}, ""});
    const std::string field = write_box(dir + "/field_size.cgns");
    resize_node(field, "/Base/Box/Flow/p", 7);
    cases.push_back({"field_size", field, {"/Base/Box/Flow/p", "counts disagree"}, ""});
  }
  {
    // An ADF file whose root node's sub-node table claims 40 entries where the node header
    // allows 8: the CGNS library's ADF code would read all 40 into a buffer of 8 (a fuzzing
    // finding: a heap overflow in ADFI_read_sub_node_table). hv refuses it first.
    HV_CG(cg_set_file_type(CG_FILE_ADF));
    const std::string adf = write_box(dir + "/adf_table.cgns");
    HV_CG(cg_set_file_type(CG_FILE_HDF5));
    std::fstream f(adf, std::ios::in | std::ios::out | std::ios::binary);
    auto hex = [&](uint64_t at, int digits) {
      std::string text(size_t(digits), '\0');
      f.seekg(std::streamoff(at));
      f.read(text.data(), digits);
      return std::stoull(text, nullptr, 16);
    };
    constexpr uint64_t kRoot = 266;    // the root node header (after file header and free chunks)
    REQUIRE(hex(kRoot + 76, 8) == 8);  // entries_for_sub_nodes
    const uint64_t table = hex(kRoot + 84, 8) * 4096 + hex(kRoot + 92, 4);
    const uint64_t end = table + 16 + 44 * 40;
    const std::string pointer = fmt::format("{:08X}{:04X}", end / 4096, end % 4096);
    f.seekp(std::streamoff(table + 4));
    f.write(pointer.data(), 12);
    f.close();
    cases.push_back(
        {"adf_table", adf, {"ADF node /", "sub-node table of 40 entries", "header says 8"}, ""});

    // A coordinate node that declares 2 billion values in a file of a few KB: hv would size
    // the mesh by it (the audit of allocations sized by input). In an ADF file of version A
    // the dimensions are 8 hex digits each, 130 bytes into the node header.
    HV_CG(cg_set_file_type(CG_FILE_ADF));
    const std::string dims = write_box(dir + "/adf_dims.cgns");
    HV_CG(cg_set_file_type(CG_FILE_HDF5));
    std::ifstream in(dims, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    in.close();
    const size_t node = bytes.find("NoDeCoordinateX");
    REQUIRE(node != std::string::npos);
    bytes.replace(node + 130, 8, "7FFFFFF0");
    std::ofstream(dims, std::ios::binary | std::ios::trunc) << bytes;
    // A data chunk longer than its node declares: the library copies all of it into a
    // buffer of the declared size (a fuzzing finding: a write past a freed buffer).
    {
      std::string longer = bytes;
      longer.replace(node + 130, 8, "0000000C");  // the dimension as written
      const uint64_t chunk = std::stoull(longer.substr(node + 230, 8), nullptr, 16) * 4096 +
                             std::stoull(longer.substr(node + 238, 4), nullptr, 16);
      const uint64_t end = std::stoull(longer.substr(chunk + 4, 8), nullptr, 16) * 4096 +
                           std::stoull(longer.substr(chunk + 12, 4), nullptr, 16) + 8;
      longer.replace(chunk + 4, 12, fmt::format("{:08X}{:04X}", end / 4096, end % 4096));
      const std::string path = dir + "/adf_chunk.cgns";
      std::ofstream(path, std::ios::binary | std::ios::trunc) << longer;
      cases.push_back(
          {"adf_chunk",
           path,
           {"/Base/Box/GridCoordinates/CoordinateX", "has a data chunk of 104 bytes", "declare 96"},
           ""});
    }
    cases.push_back({"adf_dims",
                     dims,
                     {"/Base/Box/GridCoordinates/CoordinateX", "declares 2147483632 values",
                      "more than its data can hold"},
                     ""});
  }
  for (const Case& c : cases) expect_invalid(c, dir);
}

TEST_CASE("malformed plotfiles and unpaired series exit 3 naming the file",
          "[cgns][plotfile_malformed]") {
  const std::string dir = test::fresh_dir("plotfile_malformed").string();
  const test::SeriesFixture fixture = test::write_series_fixture(dir + "/src", 2);
  const std::string& mesh = fixture.cgns;
  // The intact pair works.
  const test::ToolRun ok =
      test::run_tool("hv-preprocess", mesh + " --offbody '" + dir + "/src/plt*' --list-fields");
  INFO(ok.output);
  REQUIRE(ok.code == 0);
  CHECK_THAT(ok.output, Catch::Contains("amr"));

  auto copy = [&](const std::string& name) {
    const std::string target = dir + "/" + name;
    fs::copy(fixture.plotfiles[0], target, fs::copy_options::recursive);
    return target;
  };
  auto rewrite = [](const std::string& path,
                    const std::function<std::string(const std::string&)>& edit) {
    std::ifstream in(path, std::ios::binary);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    in.close();
    std::ofstream(path, std::ios::binary | std::ios::trunc) << edit(text);
  };
  std::vector<Case> cases;
  {
    const std::string p = copy("truncated_fab");
    const std::string data = p + "/Level_1/Cell_D_00000";
    fs::resize_file(data, fs::file_size(data) - 100);
    cases.push_back({"truncated_fab",
                     mesh,
                     {data, "truncated"},
                     "--offbody " + p + " " + fixture.plotfiles[1]});
  }
  {
    const std::string p = copy("box_count");
    rewrite(p + "/Level_2/Cell_H", [](std::string t) {
      const size_t at = t.find("(1 0");
      return t.replace(at, 4, "(2 0");
    });
    cases.push_back({"box_count",
                     mesh,
                     {p + "/Level_2/Cell_H"},
                     "--offbody " + p + " " + fixture.plotfiles[1]});
  }
  {
    // A box corner within int32 but past +-2^24: its cell count could overflow (the audit of
    // allocations sized by input).
    const std::string p = copy("huge_box");
    rewrite(p + "/Level_2/Cell_H", [](std::string t) {
      const size_t at = t.find("((", t.find("(1 0"));
      return t.insert(at + 2, "-3000000");
    });
    cases.push_back({"huge_box",
                     mesh,
                     {p + "/Level_2/Cell_H", "is not a cell-centred 3-D box"},
                     "--offbody " + p + " " + fixture.plotfiles[1]});
  }
  {
    const std::string p = copy("missing_cell_h");
    fs::remove(p + "/Level_0/Cell_H");
    cases.push_back({"missing_cell_h",
                     mesh,
                     {p + "/Level_0/Cell_H", "missing"},
                     "--offbody " + p + " " + fixture.plotfiles[1]});
  }
  {
    const std::string p = copy("bad_version");
    rewrite(p + "/Header",
            [](const std::string& t) { return "NotAPlotfile\n" + t.substr(t.find("\n") + 1); });
    cases.push_back({"bad_version",
                     mesh,
                     {p + "/Header:1", "HyperCLaw"},
                     "--offbody " + p + " " + fixture.plotfiles[1]});
  }
  {
    const std::string p = copy("wrong_level_count");
    rewrite(p + "/Header", [](const std::string& t) {
      // The variable count says one fewer than the names that follow.
      const size_t first = t.find("\n");
      return t.substr(0, first + 1) + "3" + t.substr(t.find("\n", first + 1));
    });
    cases.push_back(
        {"wrong_count", mesh, {p + "/Header"}, "--offbody " + p + " " + fixture.plotfiles[1]});
  }
  {
    // Two near-body steps, one plotfile: by time, step 1 has no partner.
    cases.push_back(
        {"unpaired", mesh, {"step 1", "no off-body step"}, "--offbody " + fixture.plotfiles[0]});
    cases.push_back(
        {"no_match", mesh, {"no plotfile directory"}, "--offbody '" + dir + "/nothing*'"});
  }
  for (const Case& c : cases) expect_invalid(c, dir);
}
