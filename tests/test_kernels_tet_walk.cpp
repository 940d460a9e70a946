// Tetrahedral cell walking (kernels/tet_walk.h): the Plücker exit test, rays along faces,
// along edges and through vertices (no leak, no loop, same answer as a jittered ray), and
// cell location by walking.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "render_fixtures.h"

using namespace hv;
using namespace hv::test;

namespace {

// A 3x3x3 box of Kuhn-split unit cubes over [0, 3]^3: 162 tetrahedra, many rays through its
// vertices and along its edges and faces.
StepArrays grid_step() {
  MeshBuilder mesh;
  mesh.add_grid({0, 0, 0}, {3, 3, 3}, 3, 3, 3, 0);
  return make_step(mesh, [](const Vec3f& p) { return 0.1f * p.x + 0.05f * p.y + 0.02f * p.z; });
}

// A camera of one pixel whose ray is (origin, dir).
CameraView one_ray(const Vec3f& origin, const Vec3f& dir) {
  CameraView cam;
  cam.origin = origin;
  cam.forward = normalize(dir);
  cam.top_left = normalize(dir);
  cam.width = cam.height = 1;
  return cam;
}

// Constant extinction 1: the opacity tells the length walked, -ln(1 - alpha).
RenderSettings unit_extinction(Method method) {
  return settings_for(method, 0.0f, 1.0f, 2, [](float) { return Vec4f{1, 1, 1, 1}; });
}

double chord_in_box(const Vec3f& o, const Vec3f& d_in, float lo, float hi) {
  const Vec3f d = normalize(d_in);
  float t0 = 0.0f, t1 = INFINITY;
  if (!clip_ray_to_box(Ray{o, d}, Box3f{{lo, lo, lo}, {hi, hi, hi}}, t0, t1)) return 0.0;
  return t1 - t0;
}

}  // namespace

TEST_CASE("Plücker side products agree across a shared face", "[kernels][tet_walk]") {
  const StepArrays step = grid_step();
  const StepView view = step.view();
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 4.0f);
  int checked = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const Ray ray{{u(rng), u(rng), u(rng)}, normalize(Vec3f{u(rng), u(rng), u(rng)})};
    for (size_t t = 0; t < step.tets.size(); ++t) {
      const TetExit exit = tet_exit(view, int32_t(t), -1, ray);
      const int32_t next = step.neighbors[t].n[exit.face];
      if (next < 0 || !exit.consistent) continue;
      // The neighbour sees the shared face as entering (all sides <= 0), never as an exit.
      const int32_t back = tet_face_toward(view, next, int32_t(t));
      REQUIRE(back >= 0);
      int a, b, c;
      tet_face_vertices(back, a, b, c);
      const TetSides sides = tet_sides(view, step.tets[next], ray);
      CHECK(sides.directed(a, b) <= 0.0f);
      CHECK(sides.directed(b, c) <= 0.0f);
      CHECK(sides.directed(c, a) <= 0.0f);
      ++checked;
    }
  }
  CHECK(checked > 300);
}

TEST_CASE("exit point of a single tetrahedron", "[kernels][tet_walk]") {
  MeshBuilder mesh;
  mesh.add_vertex({0, 0, 0});
  mesh.add_vertex({1, 0, 0});
  mesh.add_vertex({0, 1, 0});
  mesh.add_vertex({0, 0, 1});
  mesh.add_tet(0, 1, 2, 3, 0);
  const StepArrays step = make_step(mesh, [](const Vec3f& p) { return p.x + 2 * p.y + 4 * p.z; });
  // From inside toward +z: leaves through the slanted face 0 at z = 1 - 0.1 - 0.2.
  const Ray ray{{0.1f, 0.2f, 0.05f}, {0, 0, 1}};
  const TetExit exit = tet_exit(step.view(), 0, -1, ray);
  CHECK(exit.face == 0);
  CHECK(exit.consistent == 1);
  CHECK(exit.t == Approx(0.65f).margin(1e-6));
  float value;
  Vec3f grad;
  tet_face_values(step.view(), 0, exit, value, grad);
  CHECK(value == Approx(0.1f + 0.4f + 4 * 0.7f).margin(1e-5));
}

TEST_CASE("rays along faces, along edges and through vertices neither leak nor loop",
          "[kernels][tet_walk][render]") {
  StepArrays step = grid_step();
  build_kd(step, 4);
  Renderer renderer;
  renderer.set_step(step.view());
  struct Case {
    const char* what;
    Vec3f origin, dir;
  };
  const Vec3f oblique = normalize(Vec3f{1.0f, 0.5f, 0.25f});
  const std::vector<Case> cases = {
      {"along the grid edge y=1 z=1", {-1, 1, 1}, {1, 0, 0}},
      {"in the interior face plane y=1", {-1, 1, 0.5f}, {1, 0, 0}},
      {"along the cube diagonals (tet edges) through vertices", {-1, -1, -1}, {1, 1, 1}},
      {"along face diagonals in the plane z=1", {-1, -1, 1}, {1, 1, 0}},
      {"obliquely through the vertex (1,1,1)", Vec3f{1, 1, 1} - oblique * 3.0f, oblique},
      {"through the vertex (2,1,2) from above", {2, 1, 5}, {0, 0, -1}},
  };
  for (const Case& c : cases) {
    const double chord = chord_in_box(c.origin, c.dir, 0.0f, 3.0f);
    REQUIRE(chord > 1.0);
    const float want = float(1.0 - std::exp(-chord));
    // The same ray moved by a small offset off every edge and face.
    const Vec3f jitter{0.0f, 7e-4f, -4e-4f};
    const double jchord = chord_in_box(c.origin + jitter, c.dir, 0.0f, 3.0f);
    for (Method method : {Method::multi_pass, Method::single_pass}) {
      INFO(c.what << ", method " << method_name(method));
      const FrameImage exact = renderer.render(one_ray(c.origin, c.dir), unit_extinction(method));
      const FrameImage jittered =
          renderer.render(one_ray(c.origin + jitter, c.dir), unit_extinction(method));
      CHECK(exact.stats.bound_hits == 0);
      CHECK(exact.rgba[0].w == Approx(want).margin(2e-5));
      CHECK(jittered.rgba[0].w == Approx(1.0 - std::exp(-jchord)).margin(2e-5));
      CHECK(exact.rgba[0].w == Approx(jittered.rgba[0].w).margin(2e-3));
    }
  }
}

TEST_CASE("a ray grazing the boundary face stays bounded and finite", "[kernels][tet_walk]") {
  StepArrays step = grid_step();
  build_kd(step, 4);
  Renderer renderer;
  renderer.set_step(step.view());
  for (Method method : {Method::multi_pass, Method::single_pass, Method::reference}) {
    const FrameImage image =
        renderer.render(one_ray({-1, 0, 0.5f}, {1, 0, 0}), unit_extinction(method));
    CHECK(image.stats.bound_hits == 0);
    CHECK(std::isfinite(image.rgba[0].w));
    // On the boundary plane: either inside (the whole chord) or outside, nothing else.
    const float a = image.rgba[0].w;
    CHECK((a < 1e-4f || a == Approx(1.0 - std::exp(-3.0)).margin(2e-3)));
  }
}

TEST_CASE("random rays through the grid recover their chord", "[kernels][tet_walk]") {
  StepArrays step = grid_step();
  Renderer renderer;
  renderer.set_step(step.view());
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 3.0f);
  std::uniform_int_distribution<int> snap(0, 3);
  for (int trial = 0; trial < 300; ++trial) {
    // Endpoints often snapped to grid vertices, so that many rays pass through vertices.
    auto point = [&] {
      Vec3f p{u(rng), u(rng), u(rng)};
      if (trial % 2 == 0) p = Vec3f{float(snap(rng)), float(snap(rng)), float(snap(rng))};
      return p;
    };
    const Vec3f a = point(), b = point();
    if (length(b - a) < 0.5f) continue;
    const Vec3f dir = normalize(b - a);
    const Vec3f origin = a - dir * 4.0f;
    const double chord = chord_in_box(origin, dir, 0.0f, 3.0f);
    const FrameImage image =
        renderer.render(one_ray(origin, dir), unit_extinction(Method::multi_pass));
    INFO("trial " << trial);
    CHECK(image.stats.bound_hits == 0);
    CHECK(image.rgba[0].w == Approx(1.0 - std::exp(-chord)).margin(5e-5));
  }
}

TEST_CASE("cell location by walking finds the containing tetrahedron", "[kernels][tet_walk]") {
  const StepArrays step = grid_step();
  const StepView view = step.view();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.01f, 2.99f);
  PixelStats stats;
  for (int trial = 0; trial < 300; ++trial) {
    const Vec3f p{u(rng), u(rng), u(rng)};
    const int32_t start = int32_t(trial * 7 % step.tets.size());
    const int32_t found = locate_by_walk(view, p, start, 1000, stats);
    REQUIRE(found >= 0);
    float w[4];
    tet_barycentric(view, found, p, w);
    for (float wk : w) CHECK(wk >= -1e-5f);
  }
  // Outside the (convex) block: -1.
  CHECK(locate_by_walk(view, {1.5f, 1.5f, 3.5f}, 0, 1000, stats) == -1);
  CHECK(stats.bound_hits == 0);
}
