// lib/mesh: cell types and geometry, the HybridStep model and its validator.
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "mesh/cell_geometry.h"
#include "mesh/hybrid_step.h"

using namespace hv;

namespace {

// One unit cell of each type in VTK node order, volume known.
struct CellFixture {
  CellType type;
  std::vector<Vec3d> nodes;
  double volume;
};

std::vector<CellFixture> unit_cells() {
  return {
      {CellType::tetra, {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, 1.0 / 6.0},
      {CellType::hexahedron,
       {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}},
       1.0},
      // VTK wedge: bottom triangle clockwise seen from the top.
      {CellType::wedge, {{0, 0, 0}, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}, {0, 1, 1}, {1, 0, 1}}, 0.5},
      {CellType::pyramid, {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.5, 1}}, 1.0 / 3.0},
  };
}

HybridStep one_cell_step(const CellFixture& cell) {
  HybridStep step;
  NearBodyBlock block;
  block.name = "cell";
  block.points = cell.nodes;
  std::vector<int32_t> ids(cell.nodes.size());
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int32_t>(i);
  block.add_cell(static_cast<uint8_t>(cell.type), ids.data(), static_cast<int>(ids.size()));
  block.arrays.push_back({"p", Association::point, 1, std::vector<float>(cell.nodes.size(), 1.0f)});
  block.arrays.push_back({"c", Association::cell, 3, {1, 2, 3}});
  step.blocks.push_back(block);
  return step;
}

HybridStep two_level_amr() {
  HybridStep step;
  step.amr.origin = {0, 0, 0};
  step.amr.spacing = {1, 1, 1};
  step.amr.refinement_ratios = {2};
  AmrPatch root;
  root.level = 0;
  root.box = {{0, 0, 0}, {7, 7, 7}};
  root.arrays.push_back({"q", Association::cell, 1, std::vector<float>(512, 0.5f)});
  AmrPatch fine;
  fine.level = 1;
  fine.box = {{4, 4, 4}, {7, 9, 11}};  // 4 x 6 x 8 cells
  fine.arrays.push_back({"q", Association::point, 1, std::vector<float>(5 * 7 * 9, 1.0f)});
  step.amr.patches = {root, fine};
  return step;
}

bool mentions(const std::vector<std::string>& problems, const std::string& text) {
  return std::any_of(problems.begin(), problems.end(),
                     [&](const std::string& p) { return p.find(text) != std::string::npos; });
}

}  // namespace

TEST_CASE("cell volumes in VTK order", "[mesh]") {
  for (const CellFixture& cell : unit_cells()) {
    INFO(cell_type_name(cell.type));
    CHECK(cell_signed_volume(cell.type, cell.nodes.data()) == Approx(cell.volume).margin(1e-12));
    // Every face of an outward-oriented cell has its normal pointing away from the centroid.
    Vec3d centroid;
    for (const Vec3d& p : cell.nodes) centroid += p;
    centroid = centroid / static_cast<double>(cell.nodes.size());
    const CellFaces& faces = cell_faces(cell.type);
    for (int f = 0; f < faces.count; ++f) {
      const Vec3d a = cell.nodes[static_cast<size_t>(faces.nodes[f][0])];
      const Vec3d b = cell.nodes[static_cast<size_t>(faces.nodes[f][1])];
      const Vec3d c = cell.nodes[static_cast<size_t>(faces.nodes[f][2])];
      CHECK(dot(cross(b - a, c - a), a - centroid) > 0);
    }
  }
}

TEST_CASE("flipping a cell reverses its volume", "[mesh]") {
  for (const CellFixture& cell : unit_cells()) {
    INFO(cell_type_name(cell.type));
    std::vector<int32_t> ids(cell.nodes.size());
    for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int32_t>(i);
    flip_cell_orientation(cell.type, ids.data());
    std::vector<Vec3d> flipped;
    for (int32_t id : ids) flipped.push_back(cell.nodes[static_cast<size_t>(id)]);
    CHECK(cell_signed_volume(cell.type, flipped.data()) == Approx(-cell.volume).margin(1e-12));
  }
}

TEST_CASE("gmsh-ordered prisms are inverted in VTK order", "[mesh]") {
  // gmsh's prism: bottom triangle counter-clockwise seen from the top.
  const std::vector<Vec3d> gmsh = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0},
                                   {0, 0, 1}, {1, 0, 1}, {0, 1, 1}};
  CHECK(cell_signed_volume(CellType::wedge, gmsh.data()) == Approx(-0.5));
}

TEST_CASE("valid steps pass the validator", "[mesh][validate]") {
  for (const CellFixture& cell : unit_cells()) {
    INFO(cell_type_name(cell.type));
    CHECK(validate(one_cell_step(cell)).empty());
  }
  const HybridStep amr = two_level_amr();
  CHECK(validate(amr).empty());
  CHECK(amr.amr.level_count() == 2);
  CHECK(amr.amr.level_spacing(1).x == 0.5);
  const Box3d fine = amr.amr.patch_bounds(amr.amr.patches[1]);
  CHECK(fine.lo == Vec3d{2, 2, 2});
  CHECK(fine.hi == Vec3d{4, 5, 6});
  CHECK_NOTHROW(require_valid(amr));
}

TEST_CASE("validator names each defect", "[mesh][validate]") {
  const CellFixture hex = unit_cells()[1];
  SECTION("empty step") {
    CHECK(mentions(validate(HybridStep{}, "series.pvd step 0"), "series.pvd step 0: empty step"));
  }
  SECTION("unsupported cell type") {
    HybridStep step = one_cell_step(hex);
    step.blocks[0].cell_types[0] = 25;
    CHECK(mentions(validate(step), "unsupported type (first: 'quadratic hexahedron', VTK id 25"));
  }
  SECTION("vertex index out of range") {
    HybridStep step = one_cell_step(hex);
    step.blocks[0].connectivity[3] = 99;
    CHECK(mentions(validate(step),
                   "block 0 'cell': 1 cells with a vertex index outside 0..7 (cells 0)"));
  }
  SECTION("inverted cells with count and ids") {
    HybridStep step = one_cell_step(hex);
    flip_cell_orientation(CellType::hexahedron, step.blocks[0].connectivity.data());
    CHECK(mentions(validate(step), "1 inverted cells (negative volume; cells 0)"));
  }
  SECTION("zero-volume cells") {
    HybridStep step = one_cell_step(unit_cells()[0]);
    step.blocks[0].points[3] = {0.5, 0.5, 0};  // apex in the base plane
    CHECK(mentions(validate(step), "1 zero-volume cells (cells 0)"));
  }
  SECTION("non-finite coordinates") {
    HybridStep step = one_cell_step(hex);
    step.blocks[0].points[5].y = std::numeric_limits<double>::quiet_NaN();
    CHECK(mentions(validate(step), "1 points with non-finite coordinates (points 5)"));
  }
  SECTION("non-finite values") {
    HybridStep step = one_cell_step(hex);
    step.blocks[0].arrays[0].values[2] = std::numeric_limits<float>::infinity();
    CHECK(mentions(validate(step), "array 'p' has 1 non-finite values (tuples 2)"));
  }
  SECTION("array length mismatch") {
    HybridStep step = one_cell_step(hex);
    step.blocks[0].arrays[1].values.push_back(4);
    CHECK(
        mentions(validate(step), "cell array 'c' has 4 values (3 components), expected 1 tuples"));
  }
  SECTION("empty block") {
    HybridStep step = one_cell_step(hex);
    step.blocks[0] = NearBodyBlock{};
    step.blocks[0].name = "blade2";
    CHECK(mentions(validate(step), "block 0 'blade2': empty block"));
  }
  SECTION("patch outside its parent level") {
    HybridStep step = two_level_amr();
    step.amr.patches[1].box = {{12, 12, 12}, {17, 17, 17}};
    step.amr.patches[1].arrays[0].values.assign(7 * 7 * 7, 1.0f);
    CHECK(mentions(validate(step), "patch 1 (level 1): lies outside level 0"));
  }
  SECTION("patch not aligned to the refinement ratio") {
    HybridStep step = two_level_amr();
    step.amr.patches[1].box = {{5, 4, 4}, {8, 9, 11}};
    CHECK(mentions(validate(step), "is not aligned to the refinement ratio 2"));
  }
  SECTION("overlapping patches on one level") {
    HybridStep step = two_level_amr();
    AmrPatch copy = step.amr.patches[1];
    step.amr.patches.push_back(copy);
    CHECK(mentions(validate(step), "patches 1 and 2 of level 1 overlap"));
  }
  SECTION("empty hierarchy") {
    HybridStep step = two_level_amr();
    step.amr.patches.erase(step.amr.patches.begin());
    CHECK(mentions(validate(step), "no patch on level 0 (empty hierarchy)"));
  }
  SECTION("patch array of the wrong size") {
    HybridStep step = two_level_amr();
    step.amr.patches[0].arrays[0].values.pop_back();
    CHECK(mentions(validate(step), "AMR patch 0 (level 0): cell array 'q' has 511 values"));
  }
  SECTION("require_valid throws invalid_input") {
    HybridStep step = one_cell_step(hex);
    step.blocks[0].connectivity[0] = -4;
    try {
      require_valid(step, "a.vtu");
      FAIL("accepted");
    } catch (const Error& e) {
      CHECK(e.code() == ExitCode::invalid_input);
      CHECK(std::string(e.what()).find("a.vtu: block 0 'cell'") != std::string::npos);
    }
  }
}
