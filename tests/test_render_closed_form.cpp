// One tetrahedron and one hexahedron (as 6 and as 5 tetrahedra) with a linear field and a
// linear transfer function, every method against the closed-form integral per pixel.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "render_fixtures.h"

using namespace hv;
using namespace hv::test;

namespace {

const Vec4f kLow{1.0f, 0.2f, 0.0f, 0.0f}, kHigh{0.0f, 0.4f, 1.0f, 3.0f};

float linear_field(const Vec3f& p) {
  return 0.2f + 0.3f * p.x + 0.2f * p.y + 0.1f * p.z;
}

// Half-spaces n.x <= c bounding a convex cell.
struct Plane {
  Vec3f n;
  float c;
};

// Emission-absorption of the 2-entry transfer function over [0, 1] along the chord where the
// ray is inside all planes. Extinction is linear in s, so the opacity is closed form; the colour
// (also linear in s) is integrated in double by the midpoint rule with 20000 steps.
Vec4f expected(const Ray& ray, const std::vector<Plane>& planes, double* chord = nullptr) {
  double t0 = 0.0, t1 = 1e30;
  for (const Plane& pl : planes) {
    const double dn = dot(pl.n, ray.dir);
    const double dist = pl.c - dot(pl.n, ray.origin);
    if (dn == 0.0) {
      if (dist < 0.0) return {};
      continue;
    }
    const double t = dist / dn;
    if (dn > 0.0)
      t1 = std::min(t1, t);
    else
      t0 = std::max(t0, t);
  }
  if (!(t1 > t0)) return {};
  const double len = t1 - t0;
  if (chord) *chord = len;
  auto field_at = [&](double t) { return double(linear_field(ray.origin + ray.dir * float(t))); };
  const double s0 = field_at(t0), s1 = field_at(t1);
  const double depth_total = len * 3.0 * 0.5 * (s0 + s1);
  const int n = 20000;
  double r = 0, g = 0, b = 0, depth = 0;
  for (int i = 0; i < n; ++i) {
    const double s = s0 + (s1 - s0) * (i + 0.5) / n;
    const double tau = 3.0 * s, dx = len / n;
    const double w = tau * std::exp(-depth - 0.5 * tau * dx) * dx;
    r += (1.0 - s) * w;
    g += (0.2 + 0.2 * s) * w;
    b += s * w;
    depth += tau * dx;
  }
  return {float(r), float(g), float(b), float(1.0 - std::exp(-depth_total))};
}

void compare_all_methods(const MeshBuilder& mesh, const std::vector<Plane>& planes) {
  StepArrays step = make_step(mesh, linear_field);
  build_kd(step, 2);
  Renderer renderer;
  renderer.set_step(step.view());
  const CameraView cam =
      make_camera_view({2.2f, 1.9f, 1.6f}, {0.35f, 0.3f, 0.3f}, {0, 0, 1}, 35.0f, 24, 24);
  int covered = 0, single_misses = 0;
  for (Method method : {Method::multi_pass, Method::single_pass, Method::reference}) {
    RenderSettings settings =
        settings_for(method, 0.0f, 1.0f, 2, [](float s) { return s < 0.5f ? kLow : kHigh; });
    settings.reference_step = 5e-4f;
    const FrameImage image = renderer.render(cam, settings);
    // Exact methods to float rounding; the reference to its step (midpoint rule, 5e-4).
    const double margin = method == Method::reference ? 3e-3 : 2e-4;
    INFO("method " << method_name(method));
    CHECK(image.stats.bound_hits == 0);
    CHECK(image.stats.nan_samples == 0);
    for (int py = 0; py < cam.height; ++py) {
      for (int px = 0; px < cam.width; ++px) {
        double chord = 0.0;
        const Vec4f want = expected(camera_ray(cam, px, py), planes, &chord);
        const Vec4f got = image.rgba[size_t(py) * cam.width + px];
        if (want.w > 0.01f) ++covered;
        INFO("pixel " << px << "," << py);
        // Single-pass finds the grid by probing points (paper 6.2.1) at most a quarter of the
        // median edge apart (0.35 here): a shorter chord may be missed, never overcounted.
        if (method == Method::single_pass && chord < 0.36) {
          REQUIRE(got.w <= want.w + margin);
          if (got.w < want.w - margin) ++single_misses;
          continue;
        }
        REQUIRE(got.x == Approx(want.x).margin(margin));
        REQUIRE(got.y == Approx(want.y).margin(margin));
        REQUIRE(got.z == Approx(want.z).margin(margin));
        REQUIRE(got.w == Approx(want.w).margin(margin));
      }
    }
  }
  CHECK(covered > 3 * 60);
  WARN("single-pass missed " << single_misses << " silhouette pixels of "
                             << covered /
                                    3);  // the cell covers a good part of the image for each method
}

std::vector<Plane> unit_cube_planes() {
  return {{{1, 0, 0}, 1},  {{-1, 0, 0}, 0}, {{0, 1, 0}, 1},
          {{0, -1, 0}, 0}, {{0, 0, 1}, 1},  {{0, 0, -1}, 0}};
}

}  // namespace

TEST_CASE("single tetrahedron, linear field: closed form", "[render][closed_form]") {
  MeshBuilder mesh;
  mesh.add_vertex({0, 0, 0});
  mesh.add_vertex({1, 0, 0});
  mesh.add_vertex({0, 1, 0});
  mesh.add_vertex({0, 0, 1});
  mesh.add_tet(0, 1, 2, 3, 0);
  const float k = 1.0f / std::sqrt(3.0f);
  compare_all_methods(mesh, {{{-1, 0, 0}, 0}, {{0, -1, 0}, 0}, {{0, 0, -1}, 0}, {{k, k, k}, k}});
}

TEST_CASE("single hexahedron as 6 tetrahedra: closed form", "[render][closed_form]") {
  MeshBuilder mesh;
  mesh.add_grid({0, 0, 0}, {1, 1, 1}, 1, 1, 1, 0);
  REQUIRE(mesh.tets.size() == 6);
  compare_all_methods(mesh, unit_cube_planes());
}

TEST_CASE("single hexahedron as 5 tetrahedra: closed form", "[render][closed_form]") {
  MeshBuilder mesh;
  mesh.add_cube5({0, 0, 0}, {1, 1, 1}, 0);
  StepArrays step = make_step(mesh, linear_field);
  // The split is conforming: 4 interior faces, 12 boundary triangles.
  CHECK(step.boundary.size() == 12);
  compare_all_methods(mesh, unit_cube_planes());
}
