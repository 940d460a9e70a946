// Vertex gradients by weighted least squares: exact for linear fields, converging for a
// quadratic one, widening and falling back where a neighbourhood is degenerate.
#include <algorithm>
#include <cmath>
#include <random>

#include <catch2/catch.hpp>

#include "hex_grid.h"
#include "mesh/gradients.h"
#include "mesh/tetrahedralize.h"

using namespace hv;

namespace {

// The unit cube as n^3 jittered hexahedra (shuffled ids), tetrahedralized.
TetBlock unit_cube_tets(int n, double jitter_fraction, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-jitter_fraction / n, jitter_fraction / n);
  const size_t points = static_cast<size_t>((n + 1) * (n + 1) * (n + 1));
  const std::vector<int32_t> ids = test::shuffled_ids(points, rng);
  const auto position = [&](int i, int j, int k) {
    Vec3d p = Vec3d(i, j, k) / static_cast<double>(n);
    const int idx[3] = {i, j, k};
    for (int a = 0; a < 3; ++a)
      if (idx[a] > 0 && idx[a] < n) p[a] += jitter(rng);
    return p;
  };
  return tetrahedralize(test::hex_grid("cube", n, n, n, position, ids));
}

}  // namespace

TEST_CASE("vertex adjacency is the symmetric, sorted edge graph", "[gradients]") {
  const std::vector<Tet> one = {{{3, 0, 2, 1}}};
  const VertexAdjacency single = build_vertex_adjacency(one, 5);
  REQUIRE(single.offsets == std::vector<int64_t>{0, 3, 6, 9, 12, 12});
  REQUIRE(single.ids == std::vector<int32_t>{1, 2, 3, 0, 2, 3, 0, 1, 3, 0, 1, 2});

  const TetBlock mesh = unit_cube_tets(3, 0.2, 4);
  const VertexAdjacency adjacency = build_vertex_adjacency(mesh.tets, mesh.points.size());
  for (size_t v = 0; v < mesh.points.size(); ++v) {
    const auto first = adjacency.ids.begin() + adjacency.offsets[v];
    const auto last = adjacency.ids.begin() + adjacency.offsets[v + 1];
    REQUIRE(std::is_sorted(first, last));
    REQUIRE(std::adjacent_find(first, last) == last);
    REQUIRE(last - first >= 3);
    for (auto it = first; it != last; ++it) {
      const auto w = static_cast<size_t>(*it);
      REQUIRE(w != v);
      REQUIRE(std::binary_search(adjacency.ids.begin() + adjacency.offsets[w],
                                 adjacency.ids.begin() + adjacency.offsets[w + 1],
                                 static_cast<int32_t>(v)));
    }
  }
  // Every tetrahedron edge is in the graph.
  for (const Tet& t : mesh.tets)
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        if (i == j) continue;
        const auto v = static_cast<size_t>(t.v[i]);
        REQUIRE(std::binary_search(adjacency.ids.begin() + adjacency.offsets[v],
                                   adjacency.ids.begin() + adjacency.offsets[v + 1], t.v[j]));
      }
}

TEST_CASE("gradients of a linear field are exact at every vertex", "[gradients]") {
  const TetBlock mesh = unit_cube_tets(4, 0.25, 9);
  const VertexAdjacency adjacency = build_vertex_adjacency(mesh.tets, mesh.points.size());
  const Vec3d slope(1.5, -2.0, 0.75);
  std::vector<float> values(mesh.points.size());
  for (size_t v = 0; v < values.size(); ++v)
    values[v] = static_cast<float>(dot(slope, mesh.points[v]) + 3.0);
  GradientStats stats;
  const std::vector<Vec3f> g = vertex_gradients(mesh.points, adjacency, values, &stats);
  REQUIRE(stats.fallbacks == 0);
  for (const Vec3f& grad : g) {
    // Float values: the fit is exact up to their rounding.
    REQUIRE(grad.x == Approx(slope.x).margin(2e-4));
    REQUIRE(grad.y == Approx(slope.y).margin(2e-4));
    REQUIRE(grad.z == Approx(slope.z).margin(2e-4));
  }
}

TEST_CASE("gradients of a quadratic field converge under refinement", "[gradients]") {
  auto field = [](const Vec3d& p) { return p.x * p.x + 2.0 * p.y * p.z - p.z * p.z; };
  auto exact = [](const Vec3d& p) { return Vec3d(2.0 * p.x, 2.0 * p.z, 2.0 * p.y - 2.0 * p.z); };
  std::vector<double> errors;
  for (int n : {4, 8, 16}) {
    const TetBlock mesh = unit_cube_tets(n, 0.15, 21);
    const VertexAdjacency adjacency = build_vertex_adjacency(mesh.tets, mesh.points.size());
    std::vector<float> values(mesh.points.size());
    for (size_t v = 0; v < values.size(); ++v)
      values[v] = static_cast<float>(field(mesh.points[v]));
    const std::vector<Vec3f> g = vertex_gradients(mesh.points, adjacency, values);
    double worst = 0.0;
    for (size_t v = 0; v < values.size(); ++v) {
      const Vec3d& p = mesh.points[v];
      // Interior vertices: one-sided boundary fits converge more slowly.
      if (std::min({p.x, p.y, p.z, 1 - p.x, 1 - p.y, 1 - p.z}) < 0.24) continue;
      worst = std::max(worst, length(Vec3d(g[v]) - exact(p)));
    }
    errors.push_back(worst);
  }
  INFO("errors " << errors[0] << " " << errors[1] << " " << errors[2]);
  REQUIRE(errors[0] > 0.0);
  REQUIRE(errors[1] < 0.7 * errors[0]);
  REQUIRE(errors[2] < 0.7 * errors[1]);
}

TEST_CASE("degenerate neighbourhoods widen to the second ring or fall back", "[gradients]") {
  // Vertex 0's neighbours 1..4 lie in its plane z = 0; vertex 1 also sees 5 above it.
  // Vertex 6 has no neighbours at all; vertex 7 has a NaN value.
  const std::vector<Vec3d> points = {{0, 0, 0},  {1, 0, 0}, {0, 1, 0}, {-1, 0, 0},
                                     {0, -1, 0}, {1, 0, 1}, {5, 5, 5}, {0, 0, -1}};
  VertexAdjacency adjacency;
  const std::vector<std::vector<int32_t>> lists = {
      {1, 2, 3, 4, 7}, {0, 5}, {0}, {0}, {0}, {1}, {}, {0}};
  for (const auto& l : lists) {
    adjacency.offsets.push_back(static_cast<int64_t>(adjacency.ids.size()));
    adjacency.ids.insert(adjacency.ids.end(), l.begin(), l.end());
  }
  adjacency.offsets.push_back(static_cast<int64_t>(adjacency.ids.size()));
  std::vector<float> values(points.size());
  for (size_t v = 0; v < points.size(); ++v)
    values[v] = static_cast<float>(2.0 * points[v].x - points[v].y + 4.0 * points[v].z);
  values[7] = std::nanf("");
  GradientStats stats;
  const std::vector<Vec3f> g = vertex_gradients(points, adjacency, values, &stats);
  // Vertex 0 widens through vertex 1 to vertex 5, vertex 1 through 0 to the plane's points;
  // both are exact again.
  REQUIRE(stats.widened == 2);
  for (size_t v : {size_t(0), size_t(1)}) {
    REQUIRE(g[v].x == Approx(2.0f).margin(1e-5));
    REQUIRE(g[v].y == Approx(-1.0f).margin(1e-5));
    REQUIRE(g[v].z == Approx(4.0f).margin(1e-5));
  }
  // 2..4 see only the plane even widened, 5 too few points, 6 none, 7 has no value.
  REQUIRE(stats.fallbacks == 6);
  REQUIRE(g[6] == Vec3f(0, 0, 0));
  // Vertex 7 falls back to its only fitted neighbour's gradient.
  REQUIRE(g[7] == g[0]);
  for (const Vec3f& grad : g) REQUIRE(is_finite(grad));
}
