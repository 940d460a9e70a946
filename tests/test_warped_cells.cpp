// Warped cells as a mesh generator makes them (issue 16): their volume as VTK measures it, the
// orientation fix that tells a mirrored cell from a tangled one, and the tetrahedralization
// that splits them another conforming way, leaves out what it cannot split, and refuses a
// block that is garbage rather than warped. The cells come from GMSH boundary layers
// (scripts/gmsh_turbine.py); the node numbers keep the order of their global ids there, so
// the rule cuts them as it did in the mesh.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <set>

#include <vtkCellData.h>
#include <vtkCellQuality.h>
#include <vtkDataArray.h>
#include <vtkHexahedron.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkPyramid.h>
#include <vtkUnstructuredGrid.h>
#include <vtkWedge.h>
#include <catch2/catch.hpp>

#include "core/error.h"
#include "hex_grid.h"
#include "mesh/cell_geometry.h"
#include "mesh/cell_orientation.h"
#include "mesh/cell_split.h"
#include "mesh/tetrahedralize.h"
#include "tet_checks.h"

using namespace hv;
using namespace hv::test;

namespace {

struct WarpedCell {
  const char* what;
  CellType type;
  std::vector<Vec3d> nodes;  // VTK order
  std::vector<int32_t> ids;  // the global order GMSH gave them
};

std::vector<WarpedCell> warped_cells() {
  return {
      // A boundary-layer hexahedron over a strongly curved surface (test-size blade, cell
      // 1391): both layer faces warped by about a third of the layer's thickness.
      {"hexahedron",
       CellType::hexahedron,
       {{0.499896042, 0.0687951834, 0.0657242686},
        {0.49989881, 0.0857501026, 0.0358814543},
        {0.445703141, 0.102504148, 0.0824284632},
        {0.39991943, 0.0688840467, 0.0722540484},
        {0.50270513, 0.071911443, 0.0769669529},
        {0.501943405, 0.0972004181, 0.0329301995},
        {0.450145299, 0.111579324, 0.0889021342},
        {0.401934741, 0.0667020293, 0.0838806267}},
       {1, 0, 3, 2, 5, 4, 7, 6}},
      // A nearly flat pyramid on a warped boundary-layer quad (small-size blade, cell 18840):
      // split along 0-2 it is negative, its bilinear base gives it +1.03e-6.
      {"pyramid",
       CellType::pyramid,
       {{0.544101051, -0.139509242, -0.0850970737},
        {0.521971912, -0.156119054, -0.0299486479},
        {0.507357023, -0.146935, -0.081980115},
        {0.530475782, -0.106376024, -0.102648471},
        {0.525927043, -0.138432775, -0.0766438886}},
       {0, 1, 2, 3, 4}},
      // A thin prism over a concave corner, its top triangle sheared and shrunk (a random
      // search's worst, rounded): the rule's cone from node 0 has a negative tetrahedron.
      {"wedge",
       CellType::wedge,
       {{0.000, 0.000, 0.000},
        {0.000, 1.000, 0.000},
        {1.000, 0.000, 0.000},
        {-0.041, -0.171, 0.054},
        {0.552, 0.929, 0.039},
        {0.581, 0.124, 0.068}},
       {0, 1, 2, 3, 4, 5}},
  };
}

// The volume VTK's interpolation gives a cell: the integral of the Jacobian determinant of its
// isoparametric map (vtkHexahedron, vtkWedge, vtkPyramid), by tensor Gauss quadrature (exact:
// the determinant is a polynomial of low degree). VTK's wedge runs its parametric triangle the
// other way round from its positive node order, so its determinant is negative there.
double vtk_volume(CellType type, const std::vector<Vec3d>& nodes) {
  const double x[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563,
                       0.8611363115940526};
  const double w[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461,
                       0.3478548451374538};
  const int n = static_cast<int>(nodes.size());
  double volume = 0.0;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k) {
        double a = 0.5 * (x[i] + 1), b = 0.5 * (x[j] + 1), c = 0.5 * (x[k] + 1);
        double weight = w[i] * w[j] * w[k] / 8.0;
        if (type == CellType::wedge) {  // the triangle r + s <= 1 from the unit square
          weight *= 1.0 - a;
          b *= 1.0 - a;
        }
        const double pcoords[3] = {a, b, c};
        double derivs[24];
        if (type == CellType::hexahedron) vtkHexahedron::InterpolationDerivs(pcoords, derivs);
        if (type == CellType::wedge) vtkWedge::InterpolationDerivs(pcoords, derivs);
        if (type == CellType::pyramid) vtkPyramid::InterpolationDerivs(pcoords, derivs);
        double jac[3][3] = {};
        for (int r = 0; r < 3; ++r)
          for (int p = 0; p < n; ++p)
            for (int d = 0; d < 3; ++d) jac[r][d] += derivs[r * n + p] * nodes[size_t(p)][d];
        const double det = jac[0][0] * (jac[1][1] * jac[2][2] - jac[1][2] * jac[2][1]) -
                           jac[0][1] * (jac[1][0] * jac[2][2] - jac[1][2] * jac[2][0]) +
                           jac[0][2] * (jac[1][0] * jac[2][1] - jac[1][1] * jac[2][0]);
        volume += weight * det;
      }
  return type == CellType::wedge ? -volume : volume;
}

// vtkCellQuality's volume (Verdict): VTK 9.1 measures tetrahedra and hexahedra only.
double cell_quality_volume(CellType type, const std::vector<Vec3d>& nodes) {
  vtkNew<vtkPoints> points;
  for (const Vec3d& p : nodes) points->InsertNextPoint(p.x, p.y, p.z);
  vtkNew<vtkUnstructuredGrid> grid;
  grid->SetPoints(points);
  std::vector<vtkIdType> ids(nodes.size());
  std::iota(ids.begin(), ids.end(), 0);
  grid->InsertNextCell(static_cast<int>(type), static_cast<vtkIdType>(ids.size()), ids.data());
  vtkNew<vtkCellQuality> quality;
  quality->SetQualityMeasureToVolume();
  quality->SetInputData(grid);
  quality->Update();
  return quality->GetOutput()->GetCellData()->GetArray("CellQuality")->GetTuple1(0);
}

// The volume with every quad cut along its 0-2 diagonal: how hv measured cells before.
double one_diagonal_volume(CellType type, const Vec3d* nodes) {
  FaceCuts cuts;
  const CellFaces& faces = cell_faces(type);
  for (int f = 0; f < faces.count; ++f)
    if (faces.size[f] == 4) cuts.cut[f] = FaceCut::diagonal_02;
  int tris[kMaxSplitTets][3];
  const int count = boundary_triangles(type, cuts, tris);
  double volume = 0.0;
  for (int t = 0; t < count; ++t)
    volume -= tet_signed_volume(nodes[tris[t][0]], nodes[tris[t][1]], nodes[tris[t][2]], nodes[0]);
  return volume;
}

NearBodyBlock single_cell(const WarpedCell& cell) {
  NearBodyBlock block;
  block.name = cell.what;
  block.points.resize(cell.nodes.size());
  for (size_t i = 0; i < cell.nodes.size(); ++i)
    block.points[static_cast<size_t>(cell.ids[i])] = cell.nodes[i];
  block.add_cell(static_cast<uint8_t>(cell.type), cell.ids.data(),
                 static_cast<int>(cell.ids.size()));
  return block;
}

}  // namespace

TEST_CASE("hv measures warped cells as VTK's interpolation does", "[warped_cells]") {
  for (const WarpedCell& cell : warped_cells()) {
    INFO(cell.what);
    const double hv_volume = cell_signed_volume(cell.type, cell.nodes.data());
    const double vtk = vtk_volume(cell.type, cell.nodes);
    CHECK(vtk > 0.0);
    CHECK(hv_volume == Approx(vtk).epsilon(1e-9));
    if (cell.type == CellType::hexahedron) {
      // Verdict's hexahedron volume is an approximation of the same integral.
      const double verdict = cell_quality_volume(cell.type, cell.nodes);
      CHECK(verdict > 0.0);
      CHECK(verdict == Approx(vtk).epsilon(0.1));
    }
    if (cell.type == CellType::pyramid) {
      // Where the old measure (one diagonal) saw an inverted cell and flipped it.
      CHECK(one_diagonal_volume(cell.type, cell.nodes.data()) < 0.0);
    }
    // Reversed, the cell is negative by every measure.
    std::vector<int32_t> order(cell.nodes.size());
    std::iota(order.begin(), order.end(), 0);
    flip_cell_orientation(cell.type, order.data());
    std::vector<Vec3d> flipped;
    for (int32_t i : order) flipped.push_back(cell.nodes[size_t(i)]);
    CHECK(cell_signed_volume(cell.type, flipped.data()) == Approx(-vtk).epsilon(1e-9));
    CHECK(vtk_volume(cell.type, flipped) == Approx(-vtk).epsilon(1e-9));
  }
}

TEST_CASE("a warped cell of each type is split another conforming way", "[warped_cells]") {
  for (const WarpedCell& cell : warped_cells()) {
    INFO(cell.what);
    const NearBodyBlock block = single_cell(cell);
    // The rule's split (and a hexahedron's centre point) has a non-positive tetrahedron.
    CellType type;
    int32_t global[8];
    Vec3d points[kSplitPoints];
    REQUIRE(load_split_cell(block, 0, type, global, points));
    REQUIRE(smallest_tet_volume(rule_split(type, global), points) <= 0.0);
    if (type == CellType::hexahedron)  // the mean of the nodes, where hv always put it
      REQUIRE(smallest_tet_volume(centre_split(type, rule_cuts(type, global), points, -INFINITY),
                                  points) <= 0.0);

    const TetBlock out = tetrahedralize(block);
    CHECK(out.warped.warped == 1);
    CHECK(out.warped.dropped == 0);
    CHECK(out.warped.other_split + out.warped.cell_point + out.warped.face_points == 1);
    CHECK(out.warped.listed[0] == 0);
    REQUIRE(!out.tets.empty());
    double sum = 0.0;
    for (const Tet& t : out.tets) {
      CHECK(tet_volume(out, t) > 0.0);
      sum += tet_volume(out, t);
    }
    // The tetrahedra fill the cell: their boundary is a triangulation of its faces, a triangle
    // as it is, a quad cut by a diagonal (2) or around its centre (4). (Their volume is the
    // cell's only where a face point cuts it: a diagonal moves a warped face's volume between
    // the cells on its two sides.)
    const CellFaces& faces = cell_faces(type);
    std::vector<int> on_face(size_t(faces.count), 0);
    for (const auto& [tri, count] : triangle_counts(out.tets)) {
      CHECK(count <= 2);
      if (count != 1) continue;
      const int f = face_of(block, 0, out, tri);
      REQUIRE(f >= 0);
      ++on_face[size_t(f)];
    }
    for (int f = 0; f < faces.count; ++f) {
      if (faces.size[f] == 3)
        CHECK(on_face[size_t(f)] == 1);
      else
        CHECK((on_face[size_t(f)] == 2 || on_face[size_t(f)] == 4));
    }
    CHECK(sum > 0.0);
    // --strict-cells restores the refusal.
    try {
      tetrahedralize(block, {true});
      FAIL("--strict-cells must refuse the warped cell");
    } catch (const Error& e) {
      CHECK(e.code() == ExitCode::invalid_input);
      CHECK(std::string(e.what()).find("cannot be split into positive tetrahedra") !=
            std::string::npos);
    }
  }
}

namespace {

// A boundary layer over a bumpy wall: an n x n x layers grid of hexahedra whose nodes in the
// 4 x 4 patch at the middle are raised by +-bump in a checkerboard, so the horizontal quads
// there are saddles warped by more than the layer is thick; points renumbered at random, so
// the rule cuts them every which way. With cap > 0 a layer of pyramids sits on top, each apex
// `cap` above its base's centre: flat ones over the saddles, which accept one diagonal only.
NearBodyBlock bumpy_layers(int n, int layers, double thickness, double bump, uint32_t seed,
                           double cap = 0.0) {
  std::mt19937 rng(seed);
  const int per_axis = n + 1;
  const std::vector<int32_t> renumber =
      test::shuffled_ids(static_cast<size_t>(per_axis * per_axis * (layers + 1)), rng);
  auto id = [&](int i, int j, int k) {
    return renumber[static_cast<size_t>(i + per_axis * (j + per_axis * k))];
  };
  NearBodyBlock block = test::hex_grid(
      "bumpy", n, n, layers,
      [&](int i, int j, int k) {
        const bool patch = std::abs(2 * i - n) <= 3 && std::abs(2 * j - n) <= 3;
        const double raise = patch ? ((i + j) % 2 == 0 ? bump : -bump) : 0.0;
        return Vec3d(i, j, k * thickness + raise);
      },
      renumber);
  if (cap > 0.0)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const int32_t base[4] = {id(i, j, layers), id(i + 1, j, layers), id(i + 1, j + 1, layers),
                                 id(i, j + 1, layers)};
        Vec3d centre;
        for (int32_t b : base) centre += block.points[size_t(b)];
        const auto apex = static_cast<int32_t>(block.points.size());
        block.points.push_back(centre * 0.25 + Vec3d(0, 0, cap));
        block.add_cell(CellType::pyramid, {base[0], base[1], base[2], base[3], apex});
      }
  return block;
}

}  // namespace

TEST_CASE("a bumpy boundary layer splits conformingly, with neighbours following",
          "[warped_cells]") {
  uint64_t face_points = 0, followers = 0;
  for (uint32_t seed : {1u, 2u, 3u}) {
    INFO("seed " << seed);
    const NearBodyBlock block = bumpy_layers(12, 3, 0.05, 0.04, seed, 0.02);
    HybridStep step;
    step.blocks.push_back(block);
    REQUIRE(validate(step).empty());  // every cell positive by VTK's measure
    const TetBlock out = tetrahedralize(block);
    const WarpedCellStats& w = out.warped;
    CHECK(w.warped > 0);
    CHECK(w.dropped == 0);
    CHECK(w.other_split + w.cell_point + w.face_points == w.warped);
    face_points += w.face_points;
    followers += w.followers;
    check_conforming(block, out);
    // The volume is the block's as VTK measures it up to how its warped faces on the wall
    // are cut (inside, a cut moves volume from one cell to its neighbour).
    double sum = 0.0, cells = 0.0;
    for (const Tet& t : out.tets) sum += tet_volume(out, t);
    for (uint64_t c = 0; c < block.cell_count(); ++c) {
      Vec3d nodes[8];
      for (int i = 0; i < block.cell_size(c); ++i)
        nodes[i] = block.points[size_t(block.cell_nodes(c)[i])];
      cells += cell_signed_volume(static_cast<CellType>(block.cell_types[c]), nodes);
    }
    CHECK(sum == Approx(cells).epsilon(0.05));
    // The same block again: the same split.
    const TetBlock again = tetrahedralize(block);
    CHECK(again.tets.size() == out.tets.size());
    CHECK(again.points.size() == out.points.size());
    CHECK(std::equal(again.tets.begin(), again.tets.end(), out.tets.begin(),
                     [](const Tet& a, const Tet& b) { return std::equal(a.v, a.v + 4, b.v); }));
  }
  // The flat pyramids over the saddles take one diagonal only, so some hexahedra below need
  // face points, and neighbours follow the changed faces.
  CHECK(face_points > 0);
  CHECK(followers > 0);
}

TEST_CASE("Steiner points take VTK's interpolated values", "[warped_cells]") {
  // A linear field is reproduced at every Steiner point of the bumpy layer (face points are
  // means of their quad, cell points VTK's shape functions of their cell).
  const NearBodyBlock block = bumpy_layers(12, 3, 0.05, 0.04, 2, 0.02);
  const TetBlock out = tetrahedralize(block);
  REQUIRE(out.warped.face_points > 0);
  REQUIRE(out.points.size() > out.source_point_count);
  auto field = [](const Vec3d& p) { return float(0.5 + 0.25 * p.x - 0.5 * p.y + 2.0 * p.z); };
  std::vector<float> values;
  for (const Vec3d& p : block.points) values.push_back(field(p));
  const std::vector<float> extended = extend_to_steiner_points(out, block, values);
  for (size_t s = out.source_point_count; s < out.points.size(); ++s)
    CHECK(extended[s] == Approx(field(out.points[s])).margin(1e-5));
}

TEST_CASE("a mirrored cell is flipped, a tangled one is kept and left out", "[warped_cells]") {
  // A cube, a second cube on top written in the other handedness, and a pyramid on the side
  // whose apex is pushed through its base into the cube (tangled, as a generator can leave a
  // pyramid): only the mirrored cube is flipped.
  NearBodyBlock block;
  block.name = "tangle";
  block.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1},      {1, 1, 1},
                  {0, 1, 1}, {0, 0, 2}, {1, 0, 2}, {1, 1, 2}, {0, 1, 2}, {0.8, 0.5, 0.5}};
  block.add_cell(CellType::hexahedron, {0, 1, 2, 3, 4, 5, 6, 7});
  block.add_cell(CellType::hexahedron, {8, 9, 10, 11, 4, 5, 6, 7});  // mirrored
  // The pyramid on the cube's x = 1 face, its base running opposite to the cube's face as
  // the neighbour of a consistent mesh, its apex pushed inside.
  block.add_cell(CellType::pyramid, {1, 2, 6, 5, 12});
  Vec3d pyramid[5] = {block.points[1], block.points[2], block.points[6], block.points[5],
                      block.points[12]};
  REQUIRE(cell_signed_volume(CellType::pyramid, pyramid) < 0.0);
  const OrientationFix fix = orient_cells(block);
  CHECK(fix.flipped == 1);
  CHECK(fix.inverted == 1);
  CHECK(std::vector<int32_t>(block.cell_nodes(1), block.cell_nodes(1) + 8) ==
        std::vector<int32_t>{4, 5, 6, 7, 8, 9, 10, 11});
  CHECK(std::vector<int32_t>(block.cell_nodes(2), block.cell_nodes(2) + 5) ==
        std::vector<int32_t>{1, 2, 6, 5, 12});
  // An isolated cell of the other handedness has nobody to say otherwise: flipped.
  NearBodyBlock alone;
  alone.name = "alone";
  alone.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  alone.add_cell(CellType::tetra, {0, 2, 1, 3});
  CHECK(orient_cells(alone).flipped == 1);
}

TEST_CASE("cells without any positive split are left out, up to a limit", "[warped_cells]") {
  // A tangled pyramid (negative by every measure, as orient_cells keeps it) among 200 good
  // tetrahedra: left out and counted; the rest is split as ever.
  NearBodyBlock block;
  block.name = "blade";
  block.points = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0.5, 0.5, -0.3}};
  block.add_cell(CellType::pyramid, {0, 1, 2, 3, 4});
  for (int t = 0; t < 200; ++t) {
    const auto base = static_cast<int32_t>(block.points.size());
    const Vec3d o(3.0 + t, 0, 0);
    block.points.insert(block.points.end(),
                        {o, o + Vec3d(1, 0, 0), o + Vec3d(0, 1, 0), o + Vec3d(0, 0, 1)});
    block.add_cell(CellType::tetra, {base, base + 1, base + 2, base + 3});
  }
  const TetBlock out = tetrahedralize(block);
  CHECK(out.tets.size() == 200);
  CHECK(out.warped.warped == 1);
  CHECK(out.warped.dropped == 1);
  CHECK(out.warped.inverted == 1);
  CHECK(out.warped.worst_cell == 0);
  CHECK(out.warped.dropped_volume == Approx(0.1 / (0.1 + 200.0 / 6.0)).epsilon(1e-6));
  for (int32_t c : out.tet_cell) CHECK(c > 0);
  const std::string text = describe_warped_cells(out.warped);
  CHECK(text.find("1 of 201 cells") != std::string::npos);
  CHECK(text.find("cells 0;") != std::string::npos);
  CHECK(text.find("1 left out") != std::string::npos);

  // Three such cells of 201 (1.5 %): more than kDropLimit, refused with the cells named.
  NearBodyBlock worse = block;
  for (int k = 0; k < 2; ++k) {
    const auto base = static_cast<int32_t>(worse.points.size());
    const Vec3d o(-3.0 - 2 * k, 0, 0);
    worse.points.insert(worse.points.end(), {o, o + Vec3d(1, 0, 0), o + Vec3d(1, 1, 0),
                                             o + Vec3d(0, 1, 0), o + Vec3d(0.5, 0.5, -0.3)});
    worse.add_cell(CellType::pyramid, {base, base + 1, base + 2, base + 3, base + 4});
  }
  try {
    tetrahedralize(worse);
    FAIL("three cells left out of 203 must be refused");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::invalid_input);
    const std::string what = e.what();
    CHECK(what.find("block 'blade': 3 cell(s) cannot be split into positive tetrahedra "
                    "(degenerate, inverted or badly warped): cells 0, 201, 202") !=
          std::string::npos);
  }
}

TEST_CASE("a garbage block is refused before any repair", "[warped_cells]") {
  // Hexahedra with their nodes in random order: most have no positive split by the rule,
  // far more than kRepairLimit of the block.
  std::mt19937 rng(5);
  NearBodyBlock block = bumpy_layers(6, 2, 1.0, 0.0, 1);
  for (uint64_t c = 0; c < block.cell_count(); ++c) {
    int32_t* ids = block.connectivity.data() + block.cell_offsets[c];
    std::shuffle(ids, ids + 8, rng);
  }
  try {
    tetrahedralize(block);
    FAIL("a garbage block must be refused");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::invalid_input);
    CHECK(std::string(e.what()).find("cannot be split into positive tetrahedra") !=
          std::string::npos);
  }
}
