// A series that hv did not make (issue 16): GMSH's boundary-layer meshes of a hub and two
// blades over a 4-level AMR grid, written by scripts/gmsh_turbine.py through VTK's writers.
// Its warped cells must not stop a run: preprocessing goes on with a warning naming them,
// hv-inspect shows them, --strict-cells refuses them, and every block's split is conforming;
// the three methods render it without walk-bound hits. A garbage mesh is still refused.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "image/image_output.h"
#include "import/vtk_series.h"
#include "mesh/cell_geometry.h"
#include "mesh/tetrahedralize.h"
#include "synth/synth_writer.h"
#include "tet_checks.h"
#include "tool_run.h"

using namespace hv;
using namespace hv::test;
namespace fs = std::filesystem;

namespace {

// The test-size GMSH series (about 6K near-body cells, 2 steps), made once per test case.
fs::path make_gmsh_series(const fs::path& dir) {
  const fs::path series = dir / "gmsh";
  const ToolRun made =
      run_command("/usr/bin/python3 " + std::string(HV_SOURCE_DIR) +
                  "/scripts/gmsh_turbine.py --size test --steps 2 -o " + series.string());
  INFO(made.output);
  INFO(
      "scripts/gmsh_turbine.py needs Debian's gmsh, python3-gmsh and python3-vtk9: "
      "scripts/deps installs them");
  REQUIRE(made.code == 0);
  REQUIRE(fs::exists(series / "series.pvd"));
  return series / "series.pvd";
}

void write_scene(const fs::path& path) {
  std::ofstream out(path);
  out << "field = \"vorticity_magnitude\"\n"
         "[image]\nsize = [64, 64]\n"
         "[camera]\nposition = [2.5, -3.5, 2.0]\nfocal_point = [0.3, 0, 0]\nup = [0, 0, 1]\n"
         "view_angle = 35\n"
         "[transfer_function]\n"
         "colors = [[0.0, 0.1, 0.2, 0.8], [0.5, 0.9, 0.9, 0.9], [1.0, 0.8, 0.1, 0.1]]\n"
         "opacity = [[0.0, 0.0], [0.3, 0.05], [1.0, 0.6]]\n"
         "[lighting]\nenabled = false\n";
}

}  // namespace

TEST_CASE("a GMSH series with warped cells preprocesses, inspects and renders", "[gmsh][apps]") {
  const fs::path dir = fresh_dir("gmsh_series");
  const fs::path pvd = make_gmsh_series(dir);
  const std::string store = (dir / "run.hvs").string();

  // The run goes on and says which cells of which block were warped.
  const ToolRun run = run_tool("hv-preprocess", pvd.string() + " -o " + store + " -q");
  INFO(run.output);
  REQUIRE(run.code == 0);
  CHECK(run.output.find("warning: ") != std::string::npos);
  CHECK(run.output.find("block 'blade_a': ") != std::string::npos);
  CHECK(run.output.find("have no positive split by the rule: cells ") != std::string::npos);

  const ToolRun step = run_tool("hv-inspect", store + " --step 1");
  INFO(step.output);
  REQUIRE(step.code == 0);
  CHECK(step.output.find("warped cells: ") != std::string::npos);
  const ToolRun step_json = run_tool("hv-inspect", store + " --step 0 --json");
  REQUIRE(step_json.code == 0);
  const nlohmann::json detail = nlohmann::json::parse(step_json.output);
  uint64_t warped = 0, repaired = 0;
  REQUIRE(detail.contains("step"));
  for (const auto& block : detail["step"]["blocks"]) {
    if (!block.contains("warped_cells")) continue;
    const auto& w = block["warped_cells"];
    warped += w["warped"].get<uint64_t>();
    repaired += w["split_otherwise"].get<uint64_t>() + w["centre_point"].get<uint64_t>() +
                w["face_points"].get<uint64_t>();
    CHECK(w["first_cells"].size() >= 1);
  }
  CHECK(warped > 0);
  CHECK(repaired > 0);

  // --strict-cells restores the refusal and leaves no store.
  const std::string strict = (dir / "strict.hvs").string();
  const ToolRun refused =
      run_tool("hv-preprocess", pvd.string() + " -o " + strict + " -q --strict-cells");
  INFO(refused.output);
  CHECK(refused.code == 3);
  CHECK(refused.output.find("cannot be split into positive tetrahedra") != std::string::npos);
  CHECK(!fs::exists(fs::path(strict) / "manifest.json"));

  // Each block's split conforms; no cell VTK measures positive was turned round.
  const Series series = open_series(pvd.string());
  ImportStats stats;
  const HybridStep imported = read_step(series, 0, {}, &stats);
  uint64_t blocks_with_warped = 0;
  for (const NearBodyBlock& block : imported.blocks) {
    INFO("block " << block.name);
    const TetBlock out = tetrahedralize(block);
    check_conforming(block, out);
    blocks_with_warped += out.warped.any() ? 1 : 0;
    double tets = 0.0, cells = 0.0;
    for (const Tet& t : out.tets) tets += tet_volume(out, t);
    for (uint64_t c = 0; c < block.cell_count(); ++c) {
      Vec3d nodes[8];
      for (int i = 0; i < block.cell_size(c); ++i)
        nodes[i] = block.points[size_t(block.cell_nodes(c)[i])];
      cells += cell_signed_volume(static_cast<CellType>(block.cell_types[c]), nodes);
    }
    CHECK(tets == Approx(cells).epsilon(2e-3));  // cut warped faces on the wall, a hole or two
  }
  CHECK(blocks_with_warped >= 1);

  // The three methods walk the grid without hitting their step bounds.
  write_scene(dir / "shot.toml");
  for (const char* method : {"single", "multi", "reference"}) {
    INFO("method " << method);
    const fs::path stats_file = dir / (std::string("stats_") + method + ".json");
    const ToolRun render =
        run_tool("hv-render", store + " --scene " + (dir / "shot.toml").string() + " -o '" +
                                  (dir / (std::string(method) + ".%04d.exr")).string() +
                                  "' --steps 0-1:1 --method " + method + " --stats " +
                                  stats_file.string() + " -q");
    INFO(render.output);
    REQUIRE(render.code == 0);
    std::ifstream in(stats_file);
    const nlohmann::json rendered = nlohmann::json::parse(in);
    REQUIRE(rendered["frames"].size() == 2);
    for (const auto& frame : rendered["frames"]) {
      CHECK(frame["bound_hits"].get<uint64_t>() == 0);
      CHECK(frame["nan_samples"].get<uint64_t>() == 0);
    }
    CHECK(render.output.find("stopped at a walk bound") == std::string::npos);
  }
  // Single- and multi-pass against the reference: 40 dB at least (issue 16), with the blade
  // roots taken from the blades' finer cells inside the hub block in all three.
  for (const char* method : {"single", "multi"}) {
    for (int frame = 0; frame < 2; ++frame) {
      char name[64];
      std::snprintf(name, sizeof name, ".%04d.exr", frame);
      const LoadedImage got = read_image((dir / (std::string(method) + name)).string());
      const LoadedImage want = read_image((dir / (std::string("reference") + name)).string());
      REQUIRE(got.pixels.size() == want.pixels.size());
      double sum = 0.0;
      for (size_t i = 0; i < got.pixels.size(); ++i) {
        const double d = double(got.pixels[i]) - double(want.pixels[i]);
        sum += d * d;
      }
      const double rms = std::sqrt(sum / double(got.pixels.size()));
      const double db = rms > 0.0 ? 20.0 * std::log10(1.0 / rms) : 200.0;
      INFO("method " << method << ", frame " << frame << ": " << db << " dB");
      CHECK(db >= 40.0);
    }
  }
}

TEST_CASE("a garbage mesh is still refused with the cells named", "[gmsh][apps]") {
  // Hexahedra whose nodes were written in random order: most cannot be split into positive
  // tetrahedra any way, far past what warping makes.
  NearBodyBlock block;
  block.name = "garbage";
  std::mt19937 rng(3);
  const int n = 5;
  auto id = [&](int i, int j, int k) { return int32_t(i + (n + 1) * (j + (n + 1) * k)); };
  for (int k = 0; k <= n; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) block.points.push_back(Vec3d(i, j, k));
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        int32_t h[8] = {
            id(i, j, k),     id(i + 1, j, k),     id(i + 1, j + 1, k),     id(i, j + 1, k),
            id(i, j, k + 1), id(i + 1, j, k + 1), id(i + 1, j + 1, k + 1), id(i, j + 1, k + 1)};
        std::shuffle(h, h + 8, rng);
        block.add_cell(static_cast<uint8_t>(CellType::hexahedron), h, 8);
      }
  block.arrays.push_back({"p", Association::point, 1, std::vector<float>(block.points.size())});
  const fs::path dir = fresh_dir("gmsh_garbage");
  write_block_vtu(block, (dir / "garbage.vtu").string());
  write_pvd((dir / "series.pvd").string(), {{0.0, 0, "garbage.vtu", "garbage"}});
  const ToolRun run = run_tool("hv-preprocess",
                               (dir / "series.pvd").string() + " -o " + (dir / "run.hvs").string());
  INFO(run.output);
  CHECK(run.code == 3);
  CHECK(run.output.find("block 'garbage': ") != std::string::npos);
  CHECK(run.output.find("cell(s) cannot be split into positive tetrahedra (degenerate, "
                        "inverted or badly warped): cells ") != std::string::npos);
}
