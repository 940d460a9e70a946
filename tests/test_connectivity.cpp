// Face connectivity and boundary triangles (DESIGN.md decision 5): symmetric neighbours, face i
// opposite vertex i, the boundary closed and facing out, non-manifold faces rejected.
#include <algorithm>
#include <cmath>
#include <random>

#include <catch2/catch.hpp>

#include "core/error.h"
#include "hex_grid.h"
#include "mesh/cell_geometry.h"
#include "mesh/connectivity.h"
#include "mesh/tetrahedralize.h"

using namespace hv;

namespace {

// A structured n^3 block of hexahedra with shuffled point ids, tetrahedralized.
TetBlock shuffled_cube_tets(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  const size_t points = static_cast<size_t>((n + 1) * (n + 1) * (n + 1));
  return tetrahedralize(test::hex_grid(
      "cube", n, n, n, [](int i, int j, int k) { return Vec3d(i, j, k); },
      test::shuffled_ids(points, rng)));
}

// Face i of a positive tetrahedron, opposite vertex i (lib/mesh/connectivity.cpp's table).
constexpr int kFace[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};

// The tet glued onto face `f` of `tet` from the other side, with a new apex vertex.
Tet glued_onto(const Tet& tet, int f, int32_t apex) {
  return {{tet.v[kFace[f][0]], tet.v[kFace[f][2]], tet.v[kFace[f][1]], apex}};
}

// `build` must throw Error(invalid_input) whose message holds every one of `parts`.
template <typename Build>
void require_invalid(Build build, const std::vector<std::string>& parts) {
  try {
    build();
    FAIL("expected an error");
  } catch (const Error& e) {
    REQUIRE(e.code() == ExitCode::invalid_input);
    const std::string what = e.what();
    INFO(what);
    for (const std::string& part : parts) REQUIRE(what.find(part) != std::string::npos);
  }
}

bool face_holds(const Tet& t, int face, int32_t v) {
  for (int i = 0; i < 4; ++i)
    if (i != face && t.v[i] == v) return true;
  return false;
}

}  // namespace

TEST_CASE("neighbours are symmetric and share the face opposite the vertex", "[connectivity]") {
  const int n = 4;
  const TetBlock mesh = shuffled_cube_tets(n, 5);
  const auto neighbors = build_connectivity(mesh.tets, mesh.points.size(), "cube");
  REQUIRE(neighbors.size() == mesh.tets.size());
  size_t boundary_faces = 0;
  for (size_t t = 0; t < mesh.tets.size(); ++t) {
    const Tet& tet = mesh.tets[t];
    for (int f = 0; f < 4; ++f) {
      const int32_t u = neighbors[t].n[f];
      if (u < 0) {
        REQUIRE(u == -1);
        ++boundary_faces;
        continue;
      }
      REQUIRE(static_cast<size_t>(u) != t);
      const Tet& other = mesh.tets[static_cast<size_t>(u)];
      // u lists t across the same three vertices.
      int back = -1;
      for (int g = 0; g < 4; ++g)
        if (neighbors[static_cast<size_t>(u)].n[g] == static_cast<int32_t>(t)) back = g;
      REQUIRE(back >= 0);
      for (int i = 0; i < 4; ++i) {
        if (i == f) continue;
        REQUIRE(face_holds(other, back, tet.v[i]));
      }
      // The vertex opposite the face is not in the neighbour.
      REQUIRE(!face_holds(other, back, tet.v[f]));
    }
  }
  // Each cube face is cut into 2 triangles: 6 sides * n^2 squares * 2.
  REQUIRE(boundary_faces == static_cast<size_t>(6 * n * n * 2));

  const auto boundary = boundary_triangles(mesh.tets, neighbors);
  REQUIRE(boundary.size() == boundary_faces);
  double area = 0.0;
  for (const BoundaryTriangle& b : boundary) {
    const Vec3d p0 = mesh.points[static_cast<size_t>(b.v[0])];
    const Vec3d p1 = mesh.points[static_cast<size_t>(b.v[1])];
    const Vec3d p2 = mesh.points[static_cast<size_t>(b.v[2])];
    const Vec3d normal = cross(p1 - p0, p2 - p0);
    area += 0.5 * length(normal);
    // Outward: the normal points away from the tetrahedron's fourth vertex...
    const Tet& tet = mesh.tets[static_cast<size_t>(b.tet)];
    int32_t inner = -1;
    for (int32_t v : tet.v)
      if (v != b.v[0] && v != b.v[1] && v != b.v[2]) inner = v;
    REQUIRE(inner >= 0);
    REQUIRE(dot(normal, mesh.points[static_cast<size_t>(inner)] - p0) < 0.0);
    // ...and out of the cube.
    const Vec3d centre = (p0 + p1 + p2) / 3.0;
    REQUIRE(dot(normal, centre - Vec3d(n / 2.0, n / 2.0, n / 2.0)) > 0.0);
  }
  REQUIRE(area == Approx(6.0 * n * n));
}

TEST_CASE("a lone tetrahedron is all boundary", "[connectivity]") {
  const std::vector<Tet> tets = {{{0, 1, 2, 3}}};
  const auto neighbors = build_connectivity(tets, 4, "one");
  for (int f = 0; f < 4; ++f) REQUIRE(neighbors[0].n[f] == -1);
  const auto boundary = boundary_triangles(tets, neighbors);
  REQUIRE(boundary.size() == 4);
  // Face i is opposite vertex i.
  for (int f = 0; f < 4; ++f) {
    REQUIRE(std::count(boundary[static_cast<size_t>(f)].v, boundary[static_cast<size_t>(f)].v + 3,
                       f) == 0);
    REQUIRE(boundary[static_cast<size_t>(f)].tet == 0);
  }
}

TEST_CASE("a face shared by three tetrahedra is rejected, naming them", "[connectivity]") {
  // Three tetrahedra on face (0, 1, 2): two below... one too many.
  const std::vector<Tet> tets = {{{0, 1, 2, 3}}, {{0, 2, 1, 4}}, {{5, 6, 7, 8}}, {{0, 2, 1, 9}}};
  require_invalid([&] { build_connectivity(tets, 10, "block 'fin'"); },
                  {"block 'fin'", "(0, 1, 2)", "3 tetrahedra (0, 1, 3)"});
}

TEST_CASE("tetrahedra with bad vertex ids are rejected", "[connectivity]") {
  REQUIRE_THROWS_AS(build_connectivity({{{0, 1, 2, 7}}}, 4, "ids"), Error);
  REQUIRE_THROWS_AS(build_connectivity({{{0, 1, 1, 3}}}, 4, "ids"), Error);
}

namespace {

// For each tet of `step`, the index of the identical tet in `base` (-1 if none).
std::vector<int64_t> previous_of(const std::vector<Tet>& base, const std::vector<Tet>& step) {
  std::vector<int64_t> previous(step.size(), -1);
  for (size_t i = 0; i < step.size(); ++i) {
    for (size_t j = 0; j < base.size(); ++j) {
      if (std::equal(step[i].v, step[i].v + 4, base[j].v)) previous[i] = static_cast<int64_t>(j);
    }
  }
  return previous;
}

void require_same(const std::vector<TetNeighbors>& a, const std::vector<TetNeighbors>& b) {
  REQUIRE(a.size() == b.size());
  for (size_t t = 0; t < a.size(); ++t) {
    INFO("tet " << t);
    REQUIRE(std::equal(a[t].n, a[t].n + 4, b[t].n));
  }
}

}  // namespace

TEST_CASE("updating connectivity from the base equals a full build", "[connectivity]") {
  const TetBlock mesh = shuffled_cube_tets(4, 11);
  const auto base_neighbors = build_connectivity(mesh.tets, mesh.points.size(), "base");
  for (uint32_t seed = 1; seed <= 6; ++seed) {
    INFO("seed " << seed);
    std::mt19937 rng(seed);
    std::vector<Tet> step;
    std::vector<Tet> reordered;  // tets kept in place but with their ids rotated: new tets
    for (const Tet& t : mesh.tets) {
      const uint32_t roll = rng() % 10;
      if (roll == 0) continue;  // blanked
      if (roll == 1) {
        // An even permutation: the same positive tet, no longer equal to the base's.
        reordered.push_back({{t.v[1], t.v[2], t.v[0], t.v[3]}});
        continue;
      }
      step.push_back(t);
    }
    std::shuffle(step.begin(), step.end(), rng);
    step.insert(step.end(), reordered.begin(), reordered.end());
    // A tet glued onto an outer boundary face of the cube (a cell that appears).
    for (size_t t = 0; t < mesh.tets.size(); ++t) {
      int f = 0;
      while (f < 4 && base_neighbors[t].n[f] != -1) ++f;
      if (f == 4) continue;
      step.push_back(glued_onto(mesh.tets[t], f, static_cast<int32_t>(mesh.points.size())));
      break;
    }
    const uint64_t vertex_count = mesh.points.size() + 1;
    const auto full = build_connectivity(step, vertex_count, "step");
    const auto updated = update_connectivity(step, vertex_count, base_neighbors,
                                             previous_of(mesh.tets, step), "step");
    require_same(updated, full);
  }
}

TEST_CASE("an updated mesh with a new tet on a kept interior face is rejected", "[connectivity]") {
  const TetBlock mesh = shuffled_cube_tets(2, 3);
  const auto base_neighbors = build_connectivity(mesh.tets, mesh.points.size(), "base");
  // An interior face of tet 0 and a new tet on it, beside the two that keep it.
  size_t t = 0;
  int f = 0;
  for (; t < mesh.tets.size(); ++t) {
    for (f = 0; f < 4; ++f)
      if (base_neighbors[t].n[f] >= 0) break;
    if (f < 4) break;
  }
  REQUIRE(t < mesh.tets.size());
  std::vector<Tet> step = mesh.tets;
  step.push_back(glued_onto(mesh.tets[t], f, static_cast<int32_t>(mesh.points.size())));
  std::vector<int64_t> previous(step.size(), -1);
  for (size_t i = 0; i < mesh.tets.size(); ++i) previous[i] = static_cast<int64_t>(i);
  require_invalid(
      [&] {
        update_connectivity(step, mesh.points.size() + 1, base_neighbors, previous, "block 'fin'");
      },
      {"block 'fin'", "shared by 3 tetrahedra"});
}
