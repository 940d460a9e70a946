// Tetrahedralization of mixed cells (DESIGN.md decision 4): positive tetrahedra, volumes that
// add up, conformity on random mixed meshes, the same volume as TetGen for the same
// triangulated boundary, the Steiner hexahedron; and cell-to-point averaging.
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <set>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "mesh/cell_geometry.h"
#include "mesh/cell_to_point.h"
#include "mesh/tetrahedralize.h"

#ifdef HV_HAVE_TETGEN
#include <tetgen.h>
#endif

using namespace hv;

namespace {

// Reference cells in VTK node order, slightly irregular so that no symmetry hides a wrong
// table (faces stay planar so the cell volume is unambiguous).
std::vector<Vec3d> reference_nodes(CellType type) {
  switch (type) {
    case CellType::tetra:
      return {{0, 0, 0}, {1.2, 0, 0}, {0.1, 0.9, 0}, {0.2, 0.3, 1.1}};
    case CellType::pyramid:
      return {{0, 0, 0}, {1.3, 0, 0}, {1.3, 1, 0}, {0, 1, 0}, {0.5, 0.4, 0.9}};
    case CellType::wedge:
      // VTK: bottom (0, 1, 2) clockwise seen from the top.
      return {{0, 0, 0}, {0, 1, 0}, {1.1, 0, 0}, {0, 0, 1.2}, {0, 1, 1.2}, {1.1, 0, 1.2}};
    case CellType::hexahedron:
      return {{0, 0, 0},   {1.5, 0, 0},   {1.5, 1, 0},   {0, 1, 0},
              {0, 0, 0.8}, {1.5, 0, 0.8}, {1.5, 1, 0.8}, {0, 1, 0.8}};
  }
  return {};
}

// One cell whose nodes are stored at the positions `perm` gives them, so that the global
// indices (and with them every diagonal) change while the geometry stays.
NearBodyBlock single_cell_block(CellType type, const std::vector<Vec3d>& nodes,
                                const std::vector<int32_t>& perm) {
  NearBodyBlock block;
  block.name = "cell";
  block.points.resize(nodes.size());
  std::vector<int32_t> ids(nodes.size());
  for (size_t i = 0; i < nodes.size(); ++i) {
    block.points[static_cast<size_t>(perm[i])] = nodes[i];
    ids[i] = perm[i];
  }
  block.add_cell(static_cast<uint8_t>(type), ids.data(), static_cast<int>(ids.size()));
  return block;
}

double tet_volume(const TetBlock& out, const Tet& t) {
  return tet_signed_volume(
      out.points[static_cast<size_t>(t.v[0])], out.points[static_cast<size_t>(t.v[1])],
      out.points[static_cast<size_t>(t.v[2])], out.points[static_cast<size_t>(t.v[3])]);
}

double block_cell_volume(const NearBodyBlock& block, uint64_t cell) {
  Vec3d nodes[8];
  for (int i = 0; i < block.cell_size(cell); ++i)
    nodes[i] = block.points[static_cast<size_t>(block.cell_nodes(cell)[i])];
  return cell_signed_volume(*cell_type_from_vtk(block.cell_types[cell]), nodes);
}

using Triangle = std::array<int32_t, 3>;

Triangle sorted_triangle(int32_t a, int32_t b, int32_t c) {
  Triangle t{a, b, c};
  std::sort(t.begin(), t.end());
  return t;
}

// Every triangle of every tetrahedron, with how many tetrahedra hold it.
std::map<Triangle, int> triangle_counts(const std::vector<Tet>& tets) {
  static const int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
  std::map<Triangle, int> counts;
  for (const Tet& t : tets)
    for (const auto& f : kFace) ++counts[sorted_triangle(t.v[f[0]], t.v[f[1]], t.v[f[2]])];
  return counts;
}

// The boundary triangles of a single cell as the rule cuts it (the input TetGen gets).
std::vector<Triangle> cell_boundary_triangles(const NearBodyBlock& block, uint64_t cell = 0) {
  const auto type = *cell_type_from_vtk(block.cell_types[cell]);
  const int32_t* ids = block.cell_nodes(cell);
  const CellFaces& faces = cell_faces(type);
  std::vector<Triangle> tris;
  for (int f = 0; f < faces.count; ++f) {
    const int* n = faces.nodes[f];
    if (faces.size[f] == 3) {
      tris.push_back({ids[n[0]], ids[n[1]], ids[n[2]]});
      continue;
    }
    int smallest = 0;
    for (int i = 1; i < 4; ++i)
      if (ids[n[i]] < ids[n[smallest]]) smallest = i;
    if (smallest % 2 == 0) {
      tris.push_back({ids[n[0]], ids[n[1]], ids[n[2]]});
      tris.push_back({ids[n[0]], ids[n[2]], ids[n[3]]});
    } else {
      tris.push_back({ids[n[0]], ids[n[1]], ids[n[3]]});
      tris.push_back({ids[n[1]], ids[n[2]], ids[n[3]]});
    }
  }
  return tris;
}

// The volume enclosed by the cell's rule-cut boundary (exact also for warped faces).
double rule_cell_volume(const NearBodyBlock& block, uint64_t cell) {
  const Vec3d reference = block.points[static_cast<size_t>(block.cell_nodes(cell)[0])];
  double volume = 0.0;
  for (const Triangle& t : cell_boundary_triangles(block, cell))
    volume -= tet_signed_volume(block.points[static_cast<size_t>(t[0])],
                                block.points[static_cast<size_t>(t[1])],
                                block.points[static_cast<size_t>(t[2])], reference);
  return volume;
}

// Checks one single-cell split: positive, volumes add up, the cell's rule-cut boundary is
// exactly the split's boundary, the interior triangles are shared by two tetrahedra.
void check_single_cell(const NearBodyBlock& block, const TetBlock& out) {
  double sum = 0.0;
  for (const Tet& t : out.tets) {
    const double v = tet_volume(out, t);
    REQUIRE(v > 0.0);
    sum += v;
  }
  REQUIRE(sum == Approx(block_cell_volume(block, 0)).epsilon(1e-12));
  REQUIRE(sum == Approx(rule_cell_volume(block, 0)).epsilon(1e-12));
  for (int32_t c : out.tet_cell) REQUIRE(c == 0);
  std::set<Triangle> expected_boundary;
  for (const Triangle& t : cell_boundary_triangles(block))
    expected_boundary.insert(sorted_triangle(t[0], t[1], t[2]));
  std::set<Triangle> boundary;
  for (const auto& [tri, count] : triangle_counts(out.tets)) {
    REQUIRE(count <= 2);
    if (count == 1) boundary.insert(tri);
  }
  REQUIRE(boundary == expected_boundary);
}

}  // namespace

TEST_CASE("every cell type splits into positive tetrahedra for every node numbering",
          "[tetrahedralize]") {
  std::mt19937 rng(7);
  for (CellType type :
       {CellType::tetra, CellType::pyramid, CellType::wedge, CellType::hexahedron}) {
    const std::vector<Vec3d> nodes = reference_nodes(type);
    REQUIRE(cell_signed_volume(type, nodes.data()) > 0.0);
    std::vector<int32_t> perm(nodes.size());
    std::iota(perm.begin(), perm.end(), 0);
    std::set<size_t> hex_counts;
    // All numberings of the smaller cells; a random sample of the hexahedron's 40320.
    const int trials = type == CellType::hexahedron ? 3000 : 720;
    int done = 0;
    do {
      if (type == CellType::hexahedron) std::shuffle(perm.begin(), perm.end(), rng);
      const NearBodyBlock block = single_cell_block(type, nodes, perm);
      const TetBlock out = tetrahedralize(block);
      INFO(cell_type_name(type) << " numbering " << done);
      check_single_cell(block, out);
      REQUIRE(out.steiner_cell.empty());
      REQUIRE(out.source_point_count == nodes.size());
      switch (type) {
        case CellType::tetra:
          REQUIRE(out.tets.size() == 1);
          break;
        case CellType::pyramid:
          REQUIRE(out.tets.size() == 2);
          break;
        case CellType::wedge:
          REQUIRE(out.tets.size() == 3);
          break;
        case CellType::hexahedron:
          REQUIRE((out.tets.size() == 5 || out.tets.size() == 6));
          hex_counts.insert(out.tets.size());
          break;
      }
      ++done;
    } while (done < trials &&
             (type == CellType::hexahedron || std::next_permutation(perm.begin(), perm.end())));
    if (type == CellType::hexahedron) REQUIRE(hex_counts == std::set<size_t>{5, 6});
  }
}

TEST_CASE("a gmsh prism, flipped to VTK order, splits into positive tetrahedra",
          "[tetrahedralize]") {
  // gmsh: bottom (0, 1, 2) counter-clockwise seen from the top.
  const std::vector<Vec3d> gmsh = {{0, 0, 0},   {1.1, 0, 0},   {0, 1, 0},
                                   {0, 0, 1.2}, {1.1, 0, 1.2}, {0, 1, 1.2}};
  REQUIRE(cell_signed_volume(CellType::wedge, gmsh.data()) < 0.0);
  std::vector<int32_t> perm = {0, 1, 2, 3, 4, 5};
  do {
    std::vector<int32_t> ids = perm;
    NearBodyBlock block;
    block.name = "gmsh";
    block.points.resize(6);
    for (size_t i = 0; i < 6; ++i) block.points[static_cast<size_t>(perm[i])] = gmsh[i];
    flip_cell_orientation(CellType::wedge, ids.data());
    block.add_cell(CellType::wedge, {ids[0], ids[1], ids[2], ids[3], ids[4], ids[5]});
    REQUIRE(block_cell_volume(block, 0) == Approx(0.5 * 1.1 * 1.2));
    const TetBlock out = tetrahedralize(block);
    REQUIRE(out.tets.size() == 3);
    check_single_cell(block, out);
  } while (std::next_permutation(perm.begin(), perm.end()));
}

TEST_CASE("a warped hexahedron gets one Steiner point at its centre", "[tetrahedralize]") {
  // A badly warped hexahedron (found by a random search): corner 0, the smallest index, does
  // not see all of its far faces' triangles, but the centre sees every face.
  const std::vector<Vec3d> nodes = {{-0.43, -0.39, -0.16}, {1.08, -0.36, 0.00}, {1.27, 0.61, 0.31},
                                    {0.17, 0.66, 0.03},    {0.31, 0.11, 1.45},  {0.85, 0.31, 0.92},
                                    {1.32, 1.27, 0.65},    {0.19, 1.30, 1.12}};
  REQUIRE(cell_signed_volume(CellType::hexahedron, nodes.data()) > 0.0);
  const std::vector<int32_t> perm = {0, 1, 2, 3, 4, 5, 6, 7};
  NearBodyBlock block = single_cell_block(CellType::hexahedron, nodes, perm);
  block.arrays.push_back({"p", Association::point, 1, {1, 2, 3, 4, 5, 6, 7, 8}});
  const TetBlock out = tetrahedralize(block);
  REQUIRE(out.steiner_cell == std::vector<int32_t>{0});
  REQUIRE(out.points.size() == 9);
  REQUIRE(out.tets.size() == 12);
  Vec3d centre;
  for (const Vec3d& p : nodes) centre += p;
  centre = centre / 8.0;
  REQUIRE(out.points[8].x == Approx(centre.x));
  REQUIRE(out.points[8].y == Approx(centre.y));
  REQUIRE(out.points[8].z == Approx(centre.z));
  double sum = 0.0;
  for (const Tet& t : out.tets) {
    REQUIRE(tet_volume(out, t) > 0.0);
    REQUIRE(std::count(t.v, t.v + 4, 8) == 1);
    sum += tet_volume(out, t);
  }
  REQUIRE(sum == Approx(rule_cell_volume(block, 0)).epsilon(1e-12));
  const std::vector<float> values = extend_to_steiner_points(out, block, block.arrays[0].values);
  REQUIRE(values.size() == 9);
  REQUIRE(values[8] == Approx(4.5f));
  REQUIRE(values[3] == 4.0f);
}

TEST_CASE("a cell that cannot be split is rejected with its block and cell", "[tetrahedralize]") {
  NearBodyBlock block;
  block.name = "wing";
  block.points = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}};
  block.add_cell(CellType::tetra, {0, 1, 2, 3});
  block.add_cell(CellType::tetra, {0, 1, 4, 2});  // flat: all four in z = 0
  try {
    tetrahedralize(block);
    FAIL("expected an error");
  } catch (const Error& e) {
    REQUIRE(e.code() == ExitCode::invalid_input);
    const std::string what = e.what();
    REQUIRE(what.find("wing") != std::string::npos);
    REQUIRE(what.find("cells 1") != std::string::npos);
  }
}

namespace {

// A jittered structured grid of n^3 hexahedra with randomly renumbered points; some hexahedra
// become 6 pyramids around a new centre point, some of those pyramids 2 tetrahedra, and some
// hexahedra 2 prisms where their opposite faces' rule diagonals are parallel.
NearBodyBlock random_mixed_block(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.12, 0.12);
  const int points_per_axis = n + 1;
  const int grid_points = points_per_axis * points_per_axis * points_per_axis;
  std::vector<int32_t> renumber(static_cast<size_t>(grid_points));
  std::iota(renumber.begin(), renumber.end(), 0);
  std::shuffle(renumber.begin(), renumber.end(), rng);
  NearBodyBlock block;
  block.name = "mixed";
  block.points.resize(static_cast<size_t>(grid_points));
  auto grid_id = [&](int i, int j, int k) {
    return renumber[static_cast<size_t>(i + points_per_axis * (j + points_per_axis * k))];
  };
  for (int k = 0; k <= n; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        Vec3d p(i, j, k);
        for (int a = 0; a < 3; ++a) {
          const int idx = a == 0 ? i : (a == 1 ? j : k);
          if (idx > 0 && idx < n) p[a] += jitter(rng);
        }
        block.points[static_cast<size_t>(grid_id(i, j, k))] = p;
      }
  std::uniform_int_distribution<int> pick(0, 3);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const int32_t h[8] = {grid_id(i, j, k),
                              grid_id(i + 1, j, k),
                              grid_id(i + 1, j + 1, k),
                              grid_id(i, j + 1, k),
                              grid_id(i, j, k + 1),
                              grid_id(i + 1, j, k + 1),
                              grid_id(i + 1, j + 1, k + 1),
                              grid_id(i, j + 1, k + 1)};
        const int choice = pick(rng);
        if (choice == 1) {
          // 6 pyramids around the centre; each base is the outward face reversed.
          Vec3d centre;
          for (int32_t id : h) centre += block.points[static_cast<size_t>(id)];
          const auto apex = static_cast<int32_t>(block.points.size());
          block.points.push_back(centre / 8.0);
          const CellFaces& faces = cell_faces(CellType::hexahedron);
          for (int f = 0; f < 6; ++f) {
            const int* q = faces.nodes[f];
            const int32_t base[4] = {h[q[0]], h[q[3]], h[q[2]], h[q[1]]};
            if (pick(rng) == 0) {
              // Two tetrahedra, the base cut by the same rule the splitter uses.
              const int32_t* smallest = std::min_element(base, base + 4);
              const int s = static_cast<int>(smallest - base);
              const int32_t a = base[s], b = base[(s + 1) % 4], c = base[(s + 2) % 4],
                            d = base[(s + 3) % 4];
              block.add_cell(CellType::tetra, {a, b, c, apex});
              block.add_cell(CellType::tetra, {a, c, d, apex});
            } else {
              block.add_cell(CellType::pyramid, {base[0], base[1], base[2], base[3], apex});
            }
          }
        } else if (choice == 2) {
          // Two prisms along z when the bottom and top rule diagonals are parallel.
          auto diag02 = [&](int32_t q0, int32_t q1, int32_t q2, int32_t q3) {
            const int32_t m = std::min({q0, q1, q2, q3});
            return m == q0 || m == q2;
          };
          const bool bottom = diag02(h[0], h[1], h[2], h[3]);
          const bool top = diag02(h[4], h[5], h[6], h[7]);
          if (bottom != top) {
            block.add_cell(static_cast<uint8_t>(CellType::hexahedron), h, 8);
          } else if (bottom) {
            // VTK wedge: bottom clockwise seen from the top.
            block.add_cell(CellType::wedge, {h[0], h[2], h[1], h[4], h[6], h[5]});
            block.add_cell(CellType::wedge, {h[0], h[3], h[2], h[4], h[7], h[6]});
          } else {
            block.add_cell(CellType::wedge, {h[1], h[3], h[2], h[5], h[7], h[6]});
            block.add_cell(CellType::wedge, {h[1], h[0], h[3], h[5], h[4], h[7]});
          }
        } else {
          block.add_cell(static_cast<uint8_t>(CellType::hexahedron), h, 8);
        }
      }
  return block;
}

}  // namespace

TEST_CASE("random mixed meshes tetrahedralize conformingly", "[tetrahedralize]") {
  for (uint32_t seed : {1u, 2u, 3u}) {
    const int n = 5;
    const NearBodyBlock block = random_mixed_block(n, seed);
    INFO("seed " << seed);
    for (uint64_t c = 0; c < block.cell_count(); ++c) REQUIRE(block_cell_volume(block, c) > 0);
    const TetBlock out = tetrahedralize(block);
    REQUIRE(out.tets.size() == out.tet_cell.size());
    std::vector<double> per_cell(block.cell_count(), 0.0);
    double total = 0.0;
    for (size_t t = 0; t < out.tets.size(); ++t) {
      const double v = tet_volume(out, out.tets[t]);
      REQUIRE(v > 0.0);
      per_cell[static_cast<size_t>(out.tet_cell[t])] += v;
      total += v;
    }
    REQUIRE(total == Approx(double(n) * n * n).epsilon(1e-12));
    // Each cell's tetrahedra fill exactly its rule-cut boundary (faces are warped by jitter).
    for (uint64_t c = 0; c < block.cell_count(); ++c)
      REQUIRE(per_cell[c] == Approx(rule_cell_volume(block, c)).epsilon(1e-10));
    // Conformity: interior triangles twice, boundary ones once and only on the box faces.
    for (const auto& [tri, count] : triangle_counts(out.tets)) {
      REQUIRE(count >= 1);
      REQUIRE(count <= 2);
      if (count == 1) {
        bool on_face = false;
        for (int a = 0; a < 3; ++a)
          for (double side : {0.0, double(n)}) {
            bool all = true;
            for (int32_t id : tri) all &= out.points[static_cast<size_t>(id)][a] == side;
            on_face |= all;
          }
        REQUIRE(on_face);
      }
    }
  }
}

#ifdef HV_HAVE_TETGEN
TEST_CASE("TetGen fills the same triangulated cell boundary with the same volume",
          "[tetrahedralize][tetgen]") {
  std::mt19937 rng(11);
  for (CellType type : {CellType::pyramid, CellType::wedge, CellType::hexahedron}) {
    const std::vector<Vec3d> nodes = reference_nodes(type);
    std::vector<int32_t> perm(nodes.size());
    std::iota(perm.begin(), perm.end(), 0);
    for (int trial = 0; trial < 12; ++trial) {
      std::shuffle(perm.begin(), perm.end(), rng);
      const NearBodyBlock block = single_cell_block(type, nodes, perm);
      const TetBlock out = tetrahedralize(block);
      double ours = 0.0;
      for (const Tet& t : out.tets) ours += tet_volume(out, t);

      const std::vector<Triangle> tris = cell_boundary_triangles(block);
      tetgenio in;
      tetgenio result;
      in.firstnumber = 0;
      in.numberofpoints = static_cast<int>(block.points.size());
      in.pointlist = new REAL[block.points.size() * 3];
      for (size_t i = 0; i < block.points.size(); ++i)
        for (int a = 0; a < 3; ++a) in.pointlist[i * 3 + a] = block.points[i][a];
      in.numberoffacets = static_cast<int>(tris.size());
      in.facetlist = new tetgenio::facet[tris.size()];
      for (size_t f = 0; f < tris.size(); ++f) {
        tetgenio::facet& facet = in.facetlist[f];
        facet.numberofpolygons = 1;
        facet.polygonlist = new tetgenio::polygon[1];
        facet.numberofholes = 0;
        facet.holelist = nullptr;
        facet.polygonlist[0].numberofvertices = 3;
        facet.polygonlist[0].vertexlist = new int[3];
        for (int i = 0; i < 3; ++i) facet.polygonlist[0].vertexlist[i] = tris[f][i];
      }
      // p: a piecewise linear complex; Y: keep the boundary triangles as given; Q: quiet.
      char options[] = "pYQ";
      tetrahedralize(options, &in, &result);
      REQUIRE(result.numberoftetrahedra > 0);
      double theirs = 0.0;
      for (int t = 0; t < result.numberoftetrahedra; ++t) {
        Vec3d p[4];
        for (int i = 0; i < 4; ++i) {
          const int id = result.tetrahedronlist[t * result.numberofcorners + i];
          p[i] = {result.pointlist[id * 3], result.pointlist[id * 3 + 1],
                  result.pointlist[id * 3 + 2]};
        }
        theirs += std::abs(tet_signed_volume(p[0], p[1], p[2], p[3]));
      }
      INFO(cell_type_name(type) << " trial " << trial);
      REQUIRE(ours == Approx(theirs).epsilon(1e-12));
      REQUIRE(ours == Approx(block_cell_volume(block, 0)).epsilon(1e-12));
    }
  }
}
#endif

TEST_CASE("cell data moves to the vertices volume-weighted", "[tetrahedralize][cell_to_point]") {
  // Two hexahedra side by side, the second twice as long: the shared vertices take
  // (1 * 3 + 2 * 6) / 3 = 5.
  NearBodyBlock block;
  block.name = "pair";
  for (double x : {0.0, 1.0, 3.0})
    for (double y : {0.0, 1.0})
      for (double z : {0.0, 1.0}) block.points.push_back({x, y, z});
  auto id = [](int xi, int yi, int zi) { return static_cast<int32_t>(xi * 4 + yi * 2 + zi); };
  for (int xi = 0; xi < 2; ++xi)
    block.add_cell(CellType::hexahedron,
                   {id(xi, 0, 0), id(xi + 1, 0, 0), id(xi + 1, 1, 0), id(xi, 1, 0), id(xi, 0, 1),
                    id(xi + 1, 0, 1), id(xi + 1, 1, 1), id(xi, 1, 1)});
  DataArray cells{"rho", Association::cell, 2, {3.0f, -1.0f, 6.0f, -1.0f}};
  const std::vector<float> points = cell_to_point(block, cells);
  REQUIRE(points.size() == 12 * 2);
  REQUIRE(points[static_cast<size_t>(id(0, 0, 0)) * 2] == Approx(3.0f));
  REQUIRE(points[static_cast<size_t>(id(1, 1, 0)) * 2] == Approx(5.0f));
  REQUIRE(points[static_cast<size_t>(id(2, 0, 1)) * 2] == Approx(6.0f));
  for (size_t p = 0; p < 12; ++p) REQUIRE(points[p * 2 + 1] == Approx(-1.0f));

  DataArray wrong{"rho", Association::point, 1, std::vector<float>(12, 1.0f)};
  REQUIRE_THROWS_AS(cell_to_point(block, wrong), Error);
}
