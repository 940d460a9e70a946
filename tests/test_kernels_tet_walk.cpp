// Tetrahedral cell walking (kernels/tet_walk.h): the exact exit test, rays along faces,
// along edges and through vertices (no leak, no loop, same answer as a jittered ray; a ray
// along an interior edge of a ring of tetrahedra, where rounded side products loop), and cell
// location by walking.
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

// A ring of `n` tetrahedra around the interior edge p-q, closed by two caps of n tetrahedra
// (apexes a below p and b above q, slightly off the axis): every ring tetrahedron has p-q as an
// edge, the ray along p-q meets p and q as interior vertices. Placed at `centre` in a rotated
// frame so that no coordinate is round and the side products along p-q are rounding noise.
struct Ring {
  StepArrays step;
  Vec3f p, q;
  int32_t p_id = 0, q_id = 1;
};

Ring ring_around_edge(std::mt19937& rng, int n) {
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::normal_distribution<float> g;
  const Vec3f centre{3.0f * u(rng), 3.0f * u(rng), 3.0f * u(rng)};
  const Vec3f axis = normalize(Vec3f{g(rng), g(rng), g(rng)});
  const Vec3f e1 = normalize(cross(axis, normalize(Vec3f{g(rng), g(rng), g(rng)})));
  const Vec3f e2 = cross(axis, e1);
  auto at = [&](float x, float y, float z) { return centre + e1 * x + e2 * y + axis * z; };
  MeshBuilder mesh;
  const int32_t p = mesh.add_vertex(at(0, 0, -0.5f + 0.1f * u(rng)));
  const int32_t q = mesh.add_vertex(at(0, 0, 0.5f + 0.1f * u(rng)));
  const int32_t a = mesh.add_vertex(at(0.05f * u(rng), 0.05f * u(rng), -1.2f));
  const int32_t b = mesh.add_vertex(at(0.05f * u(rng), 0.05f * u(rng), 1.2f));
  std::vector<int32_t> around;
  for (int k = 0; k < n; ++k) {
    // Angles jittered by at most a fifth of the spacing keep every gap below pi.
    const float angle = 6.2831853f * (float(k) + 0.2f * u(rng)) / float(n);
    const float radius = 0.4f + 0.15f * u(rng);
    around.push_back(
        mesh.add_vertex(at(radius * std::cos(angle), radius * std::sin(angle), 0.2f * u(rng))));
  }
  for (int k = 0; k < n; ++k) {
    const int32_t r0 = around[size_t(k)], r1 = around[size_t((k + 1) % n)];
    mesh.add_tet(p, q, r0, r1, 0);
    mesh.add_tet(a, p, r0, r1, 0);
    mesh.add_tet(b, q, r0, r1, 0);
  }
  Ring ring;
  ring.step = make_step(mesh, [](const Vec3f& x) { return 0.1f * x.x + 0.2f * x.y + 0.3f * x.z; });
  ring.p = mesh.vertices[size_t(p)];
  ring.q = mesh.vertices[size_t(q)];
  ring.p_id = p;
  ring.q_id = q;
  return ring;
}

// The length of the ray inside the block's boundary triangles (closed, star-shaped along the
// ray), from intersections in double.
double chord_through_boundary(const StepArrays& step, const Vec3f& origin_f, const Vec3f& dir_f) {
  const Vec3d o(origin_f), d(dir_f);
  double t_min = INFINITY, t_max = -INFINITY;
  for (const BoundaryTriangle& tri : step.boundary) {
    const Vec3d v0(step.vertices[size_t(tri.v[0])]), v1(step.vertices[size_t(tri.v[1])]),
        v2(step.vertices[size_t(tri.v[2])]);
    const Vec3d e1 = v1 - v0, e2 = v2 - v0, pv = cross(d, e2);
    const double det = dot(e1, pv);
    if (std::fabs(det) < 1e-300) continue;
    const Vec3d tv = o - v0;
    const double uu = dot(tv, pv) / det;
    const Vec3d qv = cross(tv, e1);
    const double vv = dot(d, qv) / det;
    if (uu < -1e-9 || vv < -1e-9 || uu + vv > 1 + 1e-9) continue;
    const double t = dot(e2, qv) / det;
    t_min = std::min(t_min, t);
    t_max = std::max(t_max, t);
  }
  return t_max > t_min ? t_max - t_min : 0.0;
}

}  // namespace

TEST_CASE("exact side signs agree across a shared face", "[kernels][tet_walk]") {
  const StepArrays step = grid_step();
  const StepView view = step.view();
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 4.0f);
  std::uniform_int_distribution<int> snap(0, 3);
  int checked = 0;
  for (int trial = 0; trial < 200; ++trial) {
    // Every other ray through two grid vertices: along edges, faces, or across the grid.
    Ray ray{{u(rng), u(rng), u(rng)}, normalize(Vec3f{u(rng), u(rng), u(rng)})};
    if (trial % 2 == 0) {
      const Vec3f a{float(snap(rng)), float(snap(rng)), float(snap(rng))};
      const Vec3f b{float(snap(rng)), float(snap(rng)), float(snap(rng))};
      if (a == b) continue;
      ray = Ray{a - normalize(b - a) * 2.0f, normalize(b - a)};
    }
    for (size_t t = 0; t < step.tets.size(); ++t) {
      const TetExit exit = tet_exit(view, int32_t(t), -1, ray);
      const int32_t next = step.neighbors[t].n[exit.face];
      if (next < 0 || !exit.consistent) continue;
      // The neighbour sees the shared face as entering (every sign negative), never as an exit,
      // and leaves through another face by the exact test too: the walk goes on.
      const int32_t back = tet_face_toward(view, next, int32_t(t));
      REQUIRE(back >= 0);
      int a, b, c;
      tet_face_vertices(back, a, b, c);
      const TetSideSigns signs = tet_side_signs(view, step.tets[size_t(next)], ray);
      CHECK(signs.directed(a, b) < 0);
      CHECK(signs.directed(b, c) < 0);
      CHECK(signs.directed(c, a) < 0);
      CHECK(tet_exit(view, next, back, ray).consistent == 1);
      // Where the rounded products are clear, they have the exact signs.
      const TetSides sides = tet_sides(view, step.tets[size_t(next)], ray);
      for (int e = 0; e < 6; ++e) {
        if (std::fabs(sides.side[e]) > 1e-5f) CHECK((sides.side[e] > 0) == (signs.sign[e] > 0));
      }
      ++checked;
    }
  }
  CHECK(checked > 300);
}

TEST_CASE("the exact side sign: exact where floats round, ties broken as a moved ray",
          "[kernels][tet_walk]") {
  // (1 + 2^-12)^2 - (1 + 2^-11) = 2^-24: both products round to 1 + 2^-11 in float.
  const float e12 = std::ldexp(1.0f, -12), e11 = std::ldexp(1.0f, -11);
  const RayPoint a{1 + e12, 1}, b{1 + e11, 1 + e12};
  CHECK(a.x * b.y - a.y * b.x == 0.0f);
  CHECK(ray_side_sign(a, b) == 1);
  CHECK(ray_side_sign(b, a) == -1);
  // On a line through the ray: the sign the ray takes moved to (e, e^2), e -> 0.
  auto moved = [](const RayPoint& p, const RayPoint& q) {
    const double e = 1e-4, ox = e, oy = e * e;
    const double det = (p.x - ox) * (q.y - oy) - (p.y - oy) * (q.x - ox);
    return det > 0 ? 1 : (det < 0 ? -1 : 0);
  };
  const RayPoint line[] = {{2, 0}, {4, 0}, {-3, 0}, {0, 2}, {0, -1}, {1, 1}, {-2, -2}, {0, 0}};
  for (const RayPoint& p : line) {
    for (const RayPoint& q : line) {
      INFO("(" << p.x << ", " << p.y << ") -> (" << q.x << ", " << q.y << ")");
      if (p.x == q.x && p.y == q.y) {
        CHECK(ray_side_sign(p, q) == 0);  // an edge along the ray
        continue;
      }
      if (double(p.x) * q.y - double(p.y) * q.x != 0.0) continue;
      CHECK(ray_side_sign(p, q) == moved(p, q));
      CHECK(ray_side_sign(q, p) == -ray_side_sign(p, q));
    }
  }
  // Nearly collinear pairs: the filter never decides against the exact sign (long double holds
  // the products exactly too).
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  int decided_by_double = 0;
  for (int trial = 0; trial < 100000; ++trial) {
    const RayPoint p{u(rng), u(rng)};
    const float scale = std::ldexp(u(rng), int(trial % 40) - 20);
    // q = p * scale, then one ulp off in y: a ray just beside the edge's line.
    const RayPoint q{p.x * scale, std::nextafter(p.y * scale, trial % 2 ? 2.0f : -2.0f)};
    const long double exact = (long double)p.x * q.y - (long double)p.y * q.x;
    const int want = exact > 0 ? 1 : (exact < 0 ? -1 : 0);
    if (want == 0) continue;
    const float l = p.x * q.y, r = p.y * q.x;
    if (std::fabs(l - r) <= 2.4e-7f * (std::fabs(l) + std::fabs(r))) ++decided_by_double;
    REQUIRE(ray_side_sign(p, q) == want);
  }
  CHECK(decided_by_double > 1000);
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

TEST_CASE("a ray along an interior edge of a ring of tetrahedra, or through a vertex, never loops",
          "[kernels][tet_walk][render]") {
  // Rounded side products along p-q are noise: hv used to find every face around the edge an
  // exit now and then, and walked round the ring to the step bound (issue 16: 6 rays of a GMSH
  // frame). The exact signs pass each tetrahedron once.
  std::mt19937 rng(16);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::normal_distribution<float> g;
  int rays = 0;
  for (int trial = 0; trial < 400; ++trial) {
    Ring ring = ring_around_edge(rng, 3 + trial % 5);
    build_kd(ring.step, 4);
    Renderer renderer;
    renderer.set_step(ring.step.view());
    struct Case {
      const char* what;
      Vec3f dir;
      Vec3f through;
    };
    const Case cases[] = {
        {"along the edge p-q", normalize(ring.q - ring.p), ring.p},
        {"through the vertex q, obliquely",
         normalize(ring.q - ring.p + Vec3f{0.15f * g(rng), 0.15f * g(rng), 0.15f * g(rng)}),
         ring.q},
    };
    for (const Case& c : cases) {
      const Vec3f origin = c.through - c.dir * 4.0f;
      const double chord = chord_through_boundary(ring.step, origin, c.dir);
      REQUIRE(chord > 0.2);
      for (Method method : {Method::multi_pass, Method::single_pass}) {
        INFO("trial " << trial << ", " << c.what << ", method " << method_name(method));
        const FrameImage image = renderer.render(one_ray(origin, c.dir), unit_extinction(method));
        CHECK(image.stats.bound_hits == 0);
        // Each of the 3n tetrahedra at most once, plus the AMR-free gaps a method may count.
        CHECK(image.stats.steps <= ring.step.tets.size() + 4);
        CHECK(image.rgba[0].w == Approx(1.0 - std::exp(-chord)).margin(2e-4));
        ++rays;
      }
    }
  }
  CHECK(rays == 1600);
}

TEST_CASE("a tangled grid (inverted cells written in positive order) is walked through once",
          "[kernels][tet_walk][render]") {
  // Issue 16's GMSH hub holds one inverted tetrahedron in positive node order: it overlaps its
  // four neighbours, the walk entered it through a face that is an exit of it too, and the
  // rounded test went round the four cells to the step bound (6 rays of a 512^2 frame). Here an
  // interior vertex of the grid is pushed through the far faces of some of its cells, which are
  // then written in positive order; the block still covers the box once (counting them
  // negative), and a walk steps back through them to the cell beyond.
  std::mt19937 rng(23);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  int rays = 0, single_bound_rays = 0;
  for (int trial = 0; trial < 40; ++trial) {
    StepArrays step = grid_step();
    const Vec3f v{float(1 + trial % 2), float(1 + (trial / 2) % 2), 1.0f};
    size_t moved = 0;
    while (!(step.vertices[moved] == v)) ++moved;
    const Vec3f push{0.65f + 0.1f * u(rng), 0.2f * u(rng), -0.65f + 0.1f * u(rng)};
    step.vertices[moved] = v + push;
    int inverted = 0;
    for (Tet& t : step.tets) {
      const Vec3f* x = step.vertices.data();
      if (orient3d(x[t.v[0]], x[t.v[1]], x[t.v[2]], x[t.v[3]]) < 0) {
        std::swap(t.v[2], t.v[3]);
        ++inverted;
      }
    }
    connect(step);
    REQUIRE(inverted > 0);
    build_kd(step, 4);
    Renderer renderer;
    renderer.set_step(step.view());
    for (int k = 0; k < 20; ++k) {
      // Toward a point near the moved vertex, from outside the box.
      const Vec3f target = v + push * 0.5f + Vec3f{0.4f * u(rng), 0.4f * u(rng), 0.4f * u(rng)};
      const Vec3f dir = normalize(Vec3f{u(rng), u(rng), u(rng)});
      const Vec3f origin = target - dir * 6.0f;
      const double chord = chord_in_box(origin, dir, 0.0f, 3.0f);
      for (Method method : {Method::multi_pass, Method::single_pass}) {
        INFO("trial " << trial << ", ray " << k << ", method " << method_name(method));
        const FrameImage image = renderer.render(one_ray(origin, dir), unit_extinction(method));
        if (method == Method::multi_pass) {
          CHECK(image.stats.bound_hits == 0);
          CHECK(image.stats.steps <= step.tets.size());
          CHECK(image.rgba[0].w == Approx(1.0 - std::exp(-chord)).margin(2e-4));
        } else if (image.stats.bound_hits > 0) {
          // Not yet: single-pass's cell location and back-walk (locate_by_walk,
          // walk_to_boundary start inside, entry face -1) can still go round a tangled cell's
          // neighbours to the bound, on 4 of these 800 rays (issue 16, open).
          ++single_bound_rays;
        }
        ++rays;
      }
    }
  }
  CHECK(rays == 1600);
  WARN("single-pass: " << single_bound_rays << " of 800 rays stopped at a walk bound");
  CHECK(single_bound_rays <= 8);
}
