// The stability suite (issue 9): where ray-casting methods are known to fail, each case states
// what every method must do and checks it. Cases already covered elsewhere are not repeated:
// rays along near-body faces and edges and through vertices (tet walk, single- and multi-pass:
// test_kernels_tet_walk.cpp), a ray grazing the boundary face, overlapping blocks, the camera
// inside blocks, the re-entrant U (single-pass's miss measured) and NaN values
// (test_render_methods.cpp), inverted and zero-volume cells (rejected by the validator,
// test_hybrid_step.cpp; flipped by the importer, test_vtk_import.cpp; warped, tangled and
// garbage cells through the tetrahedralization, test_warped_cells.cpp). Added here:
//  - rays on AMR patch faces, patch edges and corners, KD split planes and the near-body boundary
//    plane, for every method including the reference;
//  - near-flat tetrahedra (a layer 1e-4 .. 1e-7 thick inside the grid);
//  - boundary-layer prisms of aspect ratio 1e-4 through the real tetrahedralization, seen at
//    grazing incidence;
//  - near-flat and inverted prisms through validation and tetrahedralization;
//  - a cell left out of its block (no positive split): a hole inside the grid;
//  - very small and very large scenes (scale 1e-3 and 1e3) and a scene far from the origin
//    (offset 1e5);
//  - infinite field values (+inf, -inf) on the near-body grid and in the AMR.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"
#include "mesh/cell_geometry.h"
#include "mesh/hybrid_step.h"
#include "mesh/tetrahedralize.h"
#include "render_fixtures.h"

using namespace hv;
using namespace hv::test;

namespace {

constexpr Method kMethods[] = {Method::multi_pass, Method::single_pass, Method::reference};

// A linear field: every method integrates it exactly (up to the reference's step), so the
// opacity of any chord has a closed form.
float ramp_field(const Vec3f& p) {
  return 0.1f + 0.15f * p.x + 0.1f * p.y + 0.05f * p.z;
}

// Constant colour, extinction 2 s.
RenderSettings ramp_settings(Method method) {
  RenderSettings settings = settings_for(method, 0.0f, 1.0f, 2, [](float s) {
    return Vec4f{0.8f, 0.5f, 0.2f, 2.0f * s};
  });
  settings.reference_step = 2e-3f;
  return settings;
}

// The integral of ramp_field along the ray's chord through `box` (0 if it misses).
double ramp_integral(const Ray& ray, const Box3f& box) {
  float t0 = 0.0f, t1 = INFINITY;
  if (box.lo.x > box.hi.x || !clip_ray_to_box(ray, box, t0, t1) || !(t1 > t0)) return 0.0;
  const double s0 = ramp_field(ray.origin + ray.dir * t0);
  const double s1 = ramp_field(ray.origin + ray.dir * t1);
  return (t1 - t0) * 0.5 * (s0 + s1);
}

// The closed-form opacity of a ray through one box filled with ramp_field, less an empty
// `hole` box inside it.
double closed_form_alpha(const Ray& ray, const Box3f& box, const Box3f& hole = {}) {
  return 1.0 - std::exp(-2.0 * (ramp_integral(ray, box) - ramp_integral(ray, hole)));
}

struct Agreement {
  int covered = 0;  // pixels with closed-form opacity above 0.01
  int wrong = 0;    // pixels off by more than the margin
  int over = 0;     // pixels more opaque than the closed form plus the margin
};

Agreement compare_closed_form(const FrameImage& image, const CameraView& cam, const Box3f& box,
                              double margin, const Box3f& hole) {
  Agreement agreement;
  for (int py = 0; py < cam.height; ++py) {
    for (int px = 0; px < cam.width; ++px) {
      const double alpha = closed_form_alpha(camera_ray(cam, px, py), box, hole);
      const Vec4f got = image.rgba[size_t(py) * size_t(cam.width) + size_t(px)];
      if (alpha > 0.01) ++agreement.covered;
      if (std::fabs(got.w - alpha) > margin || std::fabs(got.x - 0.8 * alpha) > margin)
        ++agreement.wrong;
      if (got.w > alpha + margin) ++agreement.over;
    }
  }
  return agreement;
}

// What every method must do on a grid whose chords have a closed form: multi-pass and the
// reference match it at every pixel (margins 2e-4 and 5e-3, the reference's step error);
// single-pass may under-count thin silhouette chords that fall between its probes (paper 6.2.1),
// at most a tenth of the covered pixels, and never over-counts. No walk hits its step bound and
// no pixel is NaN.
void check_against_closed_form(const FrameImage& image, const CameraView& cam, const Box3f& box,
                               Method method, const std::string& what, const Box3f& hole = {}) {
  INFO(what << ", method " << method_name(method));
  const double margin = method == Method::reference ? 5e-3 : 2e-4;
  const Agreement a = compare_closed_form(image, cam, box, margin, hole);
  CHECK(a.covered > cam.width * cam.height / 8);
  CHECK(a.over == 0);
  if (method == Method::single_pass) {
    if (a.wrong > 0)
      WARN(what << ": single-pass under-counts " << a.wrong << " of " << a.covered << " pixels");
    CHECK(a.wrong <= a.covered / 10);
  } else {
    CHECK(a.wrong == 0);
  }
  CHECK(image.stats.bound_hits == 0);
  CHECK(all_finite(image));
}

float channel_of(const Vec4f& v, int channel) {
  return channel == 0 ? v.x : (channel == 1 ? v.y : (channel == 2 ? v.z : v.w));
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

// Moves the vertices of an add_grid() block (nz layers) so that layer k spans z_levels[k] to
// z_levels[k + 1]: a per-axis monotone map keeps every Kuhn tetrahedron positive.
void set_layer_heights(MeshBuilder& mesh, int nx, int ny, const std::vector<float>& z_levels) {
  const size_t per_layer = size_t(nx + 1) * size_t(ny + 1);
  for (size_t v = 0; v < mesh.vertices.size(); ++v) mesh.vertices[v].z = z_levels[v / per_layer];
}

// A triangulated n x n square [0, w]^2 extruded into wedge layers (VTK order, orientation
// fixed by signed volume) with the given layer heights: a boundary-layer block.
NearBodyBlock prism_layers(int n, double w, const std::vector<double>& z_levels) {
  NearBodyBlock block;
  block.name = "boundary_layer";
  const int per_layer = (n + 1) * (n + 1);
  for (double z : z_levels)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) block.points.push_back({w * i / n, w * j / n, z});
  auto id = [&](int i, int j, int k) { return int32_t(k * per_layer + j * (n + 1) + i); };
  for (size_t k = 0; k + 1 < z_levels.size(); ++k) {
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const int tris[2][3][2] = {{{0, 0}, {1, 0}, {1, 1}}, {{0, 0}, {1, 1}, {0, 1}}};
        for (const auto& tri : tris) {
          int32_t ids[6];
          for (int c = 0; c < 3; ++c) {
            ids[c] = id(i + tri[c][0], j + tri[c][1], int(k));
            ids[c + 3] = id(i + tri[c][0], j + tri[c][1], int(k) + 1);
          }
          Vec3d nodes[6];
          for (int c = 0; c < 6; ++c) nodes[c] = block.points[size_t(ids[c])];
          if (cell_signed_volume(CellType::wedge, nodes) < 0)
            flip_cell_orientation(CellType::wedge, ids);
          block.add_cell(uint8_t(CellType::wedge), ids, 6);
        }
      }
    }
  }
  return block;
}

// The renderer's step of a tetrahedralized block, with ramp_field and a KD-tree.
StepArrays step_of(const TetBlock& tets, int leaf_cells) {
  MeshBuilder mesh;
  for (const Vec3d& p : tets.points) mesh.add_vertex({float(p.x), float(p.y), float(p.z)});
  for (const Tet& t : tets.tets) mesh.add_tet(t.v[0], t.v[1], t.v[2], t.v[3], 0);
  StepArrays step = make_step(mesh, ramp_field);
  build_kd(step, leaf_cells);
  return step;
}

// The hybrid fixture moved to p * scale + offset, its field unchanged in the moved coordinates
// (gradients scaled by 1/scale), so that with extinction divided by `scale` every image is the
// same as the original's.
StepArrays transformed_hybrid(float scale, const Vec3f& offset) {
  StepArrays step = hybrid_fixture();
  auto move = [&](const Vec3f& p) { return p * scale + offset; };
  for (Vec3f& v : step.vertices) v = move(v);
  for (Vec3f& g : step.vertex_gradients) g = g * (1.0f / scale);
  for (AmrPatchView& patch : step.patches) {
    patch.origin = move(patch.origin);
    patch.spacing = patch.spacing * scale;
    patch.bounds = Box3f{move(patch.bounds.lo), move(patch.bounds.hi)};
  }
  step.domain = Box3f{move(step.domain.lo), move(step.domain.hi)};
  for (KdNode& node : step.kd_nodes)
    if (!node.is_leaf()) node.split = node.split * scale + offset[int(node.axis())];
  return step;
}

RenderSettings scaled_settings(Method method, float scale) {
  RenderSettings settings = hybrid_settings(method);
  for (Vec4f& entry : settings.transfer_function) entry.w /= scale;
  return settings;
}

}  // namespace

TEST_CASE("rays on AMR patch faces, patch edges, KD planes and the boundary plane: every method",
          "[stability]") {
  // The hybrid fixture's grids all sample one analytic field, each at its own resolution, so a
  // ray on a boundary between grids, patches or levels must get the answer of one side or a
  // blend of them: each method's pixel must lie between those of the ray moved by 3e-4 into
  // each octant around it (margin 2e-3), and single- and multi-pass must match the reference for
  // the exact ray (margin 1e-2, the methods' error on this fixture).
  StepArrays step = hybrid_fixture();
  Renderer renderer;
  renderer.set_step(step.view());
  struct Case {
    const char* what;
    Vec3f origin, dir;
  };
  const Vec3f oblique = normalize(Vec3f{1.0f, 0.8f, 0.6f});
  const std::vector<Case> cases = {
      {"in the level-1 patch face plane z=-0.5", {-3, 1.2f, -0.5f}, {1, 0, 0}},
      {"along the level-1 patch edge y=z=-0.5", {-3, -0.5f, -0.5f}, {1, 0, 0}},
      {"through the level-1 patch corner (3.5,3.5,3.5)", Vec3f{3.5f, 3.5f, 3.5f} - oblique * 6.0f,
       oblique},
      {"in the near-body boundary plane z=0 along a grid edge", {-3, 1, 0}, {1, 0, 0}},
      {"in the boundary plane x=3 of block 0, inside block 1", {3, -3, 1.25f}, {0, 1, 0}},
      {"along AMR sample rows and near-body edges x=y=1", {1, 1, -3}, {0, 0, 1}},
      {"through near-body vertices along the cube diagonal", {-1, -1, -1}, {1, 1, 1}},
  };
  constexpr float kShift = 3e-4f;
  for (const Case& c : cases) {
    RenderSettings reference_settings = hybrid_settings(Method::reference);
    reference_settings.lighting.enabled = false;
    const FrameImage reference = renderer.render(one_ray(c.origin, c.dir), reference_settings);
    REQUIRE(reference.rgba[0].w > 0.05f);  // the ray crosses the volume
    for (Method method : kMethods) {
      INFO(c.what << ", method " << method_name(method));
      RenderSettings settings = hybrid_settings(method);
      settings.lighting.enabled = false;
      const FrameImage exact = renderer.render(one_ray(c.origin, c.dir), settings);
      CHECK(exact.stats.bound_hits == 0);
      CHECK(all_finite(exact));
      // The ray moved into each of the eight octants around it.
      Vec4f lo{1e30f, 1e30f, 1e30f, 1e30f}, hi{-1e30f, -1e30f, -1e30f, -1e30f};
      for (int octant = 0; octant < 8; ++octant) {
        const Vec3f shift{octant & 1 ? kShift : -kShift, octant & 2 ? kShift : -kShift,
                          octant & 4 ? kShift : -kShift};
        const Vec4f moved = renderer.render(one_ray(c.origin + shift, c.dir), settings).rgba[0];
        lo = {std::min(lo.x, moved.x), std::min(lo.y, moved.y), std::min(lo.z, moved.z),
              std::min(lo.w, moved.w)};
        hi = {std::max(hi.x, moved.x), std::max(hi.y, moved.y), std::max(hi.z, moved.z),
              std::max(hi.w, moved.w)};
      }
      for (int channel = 0; channel < 4; ++channel) {
        INFO("channel " << channel);
        const float e = channel_of(exact.rgba[0], channel);
        CHECK(e >= channel_of(lo, channel) - 2e-3f);
        CHECK(e <= channel_of(hi, channel) + 2e-3f);
      }
      CHECK(exact.rgba[0].w == Approx(reference.rgba[0].w).margin(1e-2));
      CHECK(exact.rgba[0].z == Approx(reference.rgba[0].z).margin(1e-2));
    }
  }
}

TEST_CASE("near-flat tetrahedra: a layer 1e-4 to 1e-7 thick inside the grid", "[stability]") {
  // 2x2x3 Kuhn-split cubes over [0,2]^3 whose middle layer is squeezed to thickness eps: its
  // tetrahedra have aspect ratio eps (at 1e-7 the layer is one float ulp at z = 1). The chord
  // opacity of the whole box is closed form; the flat layer must neither leak, loop nor NaN.
  for (float eps : {1e-4f, 1e-6f, 1e-7f}) {
    MeshBuilder mesh;
    mesh.add_grid({0, 0, 0}, {2, 2, 2}, 2, 2, 3, 0);
    set_layer_heights(mesh, 2, 2, {0.0f, 1.0f, 1.0f + eps, 2.0f});
    StepArrays step = make_step(mesh, ramp_field);
    build_kd(step, 6);
    Renderer renderer;
    renderer.set_step(step.view());
    const Box3f box{{0, 0, 0}, {2, 2, 2}};
    const std::vector<CameraView> cams = {
        // Oblique, through the flat layer at every pixel.
        make_camera_view({-3.0f, -2.5f, 4.0f}, {1, 1, 1}, {0, 0, 1}, 40.0f, 24, 24),
        // Grazing: the central rows run inside or along the flat layer.
        make_camera_view({-4.0f, 1.1f, 1.0f + 0.5f * eps}, {1, 1.0f, 1.0f + 0.5f * eps}, {0, 0, 1},
                         30.0f, 24, 24),
    };
    for (size_t c = 0; c < cams.size(); ++c) {
      for (Method method : kMethods) {
        const FrameImage image = renderer.render(cams[c], ramp_settings(method));
        check_against_closed_form(
            image, cams[c], box, method,
            "flat layer " + std::to_string(eps) + ", camera " + std::to_string(c));
      }
    }
  }
}

TEST_CASE("boundary-layer prisms of aspect ratio 1e-4 at grazing incidence", "[stability]") {
  // Wedges 5e-5 thick over a 0.5-wide triangulated square (aspect 1e-4), growing by 3 per layer
  // to 0.33 total, split by the real tetrahedralization. Every method must match the closed form
  // as on any other grid, for views along the wall and a single ray inside the first layer.
  std::vector<double> z_levels{0.0};
  double thickness = 5e-5;
  for (int k = 0; k < 8; ++k, thickness *= 3.0) z_levels.push_back(z_levels.back() + thickness);
  const NearBodyBlock block = prism_layers(2, 1.0, z_levels);
  HybridStep hybrid;
  hybrid.blocks.push_back(block);
  REQUIRE(validate(hybrid).empty());  // thin but not zero-volume
  const TetBlock tets = tetrahedralize(block);
  double volume = 0.0;
  for (const Tet& t : tets.tets) {
    const double v = tet_signed_volume(tets.points[size_t(t.v[0])], tets.points[size_t(t.v[1])],
                                       tets.points[size_t(t.v[2])], tets.points[size_t(t.v[3])]);
    REQUIRE(v > 0.0);
    volume += v;
  }
  CHECK(volume == Approx(z_levels.back()).epsilon(1e-9));
  const StepArrays step = step_of(tets, 8);
  Renderer renderer;
  renderer.set_step(step.view());
  const float height = float(z_levels.back());
  const Box3f box{{0, 0, 0}, {1, 1, height}};
  const std::vector<CameraView> cams = {
      // Along the wall, a few degrees above it: most rays cross the thin layers at grazing angle.
      make_camera_view({-3.0f, 0.45f, 0.06f}, {0.5f, 0.5f, 0.02f}, {0, 0, 1}, 12.0f, 32, 32),
      // From above, obliquely.
      make_camera_view({1.2f, -0.4f, 0.8f}, {0.5f, 0.5f, 0.15f}, {0, 0, 1}, 60.0f, 24, 24),
  };
  for (size_t c = 0; c < cams.size(); ++c)
    for (Method method : kMethods)
      check_against_closed_form(renderer.render(cams[c], ramp_settings(method)), cams[c], box,
                                method, "prism layers, camera " + std::to_string(c));
  // One ray inside the first layer (z = 2.5e-5), nearly parallel to the wall.
  const Vec3f origin{-1.0f, 0.3f, 2.5e-5f};
  const Vec3f dir = normalize(Vec3f{1.0f, 0.1f, 0.0f});
  const double want = closed_form_alpha(Ray{origin, dir}, box);
  REQUIRE(want > 0.2);
  for (Method method : kMethods) {
    INFO("ray inside the first prism layer, method " << method_name(method));
    const FrameImage image = renderer.render(one_ray(origin, dir), ramp_settings(method));
    CHECK(image.stats.bound_hits == 0);
    CHECK(image.rgba[0].w == Approx(want).margin(method == Method::reference ? 5e-3 : 2e-4));
  }
}

TEST_CASE("near-flat prisms pass validation; inverted ones are rejected naming the cell",
          "[stability]") {
  // A wedge 1e-6 of its width thick is valid (the validator's zero-volume threshold is 1e-12 of
  // the cell's box) and splits into positive tetrahedra; an inverted wedge in the same block is
  // named by the validator and rejected by the tetrahedralization (the importer flips such
  // cells before either sees them: test_vtk_import.cpp).
  NearBodyBlock block = prism_layers(1, 1.0, {0.0, 1e-6, 1.0});
  HybridStep hybrid;
  hybrid.blocks.push_back(block);
  CHECK(validate(hybrid).empty());
  const TetBlock tets = tetrahedralize(block);
  for (const Tet& t : tets.tets)
    CHECK(tet_signed_volume(tets.points[size_t(t.v[0])], tets.points[size_t(t.v[1])],
                            tets.points[size_t(t.v[2])], tets.points[size_t(t.v[3])]) > 0.0);
  // Renders of the near-flat block match the closed form for every method.
  const StepArrays step = step_of(tets, 4);
  Renderer renderer;
  renderer.set_step(step.view());
  const CameraView cam =
      make_camera_view({-2.0f, -1.5f, 1.2f}, {0.5f, 0.5f, 0.3f}, {0, 0, 1}, 45.0f, 20, 20);
  for (Method method : kMethods)
    check_against_closed_form(renderer.render(cam, ramp_settings(method)), cam,
                              Box3f{{0, 0, 0}, {1, 1, 1}}, method, "near-flat prisms");

  flip_cell_orientation(CellType::wedge, block.connectivity.data() + block.cell_offsets[2]);
  hybrid.blocks[0] = block;
  const std::vector<std::string> problems = validate(hybrid);
  REQUIRE(problems.size() == 1);
  CHECK(problems[0].find("1 inverted cells (negative volume; cells 2)") != std::string::npos);
  try {
    tetrahedralize(block);
    FAIL("an inverted wedge must be rejected");
  } catch (const Error& e) {
    CHECK(e.code() == ExitCode::invalid_input);
    CHECK(std::string(e.what()).find("boundary_layer") != std::string::npos);
  }
}

TEST_CASE("a cell left out of the grid is a hole every method passes", "[stability]") {
  // A warped cell without any positive split is left out of its block (docs/geometry.md): its
  // faces become boundary inside the block. Here an inner cube of a 4 x 4 x 4 block of cubes
  // (0.25 wide) is left out; every chord through it loses exactly the hole's part of the ramp, and
  // rays that leave the grid into the hole must find it again behind it (multi-pass: at the
  // next boundary triangle; single-pass: by its probes) without hitting a walk bound.
  NearBodyBlock block;
  block.name = "holed";
  const int n = 4;
  auto id = [&](int i, int j, int k) { return int32_t(i + (n + 1) * (j + (n + 1) * k)); };
  for (int k = 0; k <= n; ++k)
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) block.points.push_back(Vec3d(i, j, k) * 0.25);
  int hole_cell = -1;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        if (i == 1 && j == 2 && k == 1) hole_cell = int(block.cell_count());
        block.add_cell(CellType::hexahedron, {id(i, j, k), id(i + 1, j, k), id(i + 1, j + 1, k),
                                              id(i, j + 1, k), id(i, j, k + 1), id(i + 1, j, k + 1),
                                              id(i + 1, j + 1, k + 1), id(i, j + 1, k + 1)});
      }
  TetBlock tets = tetrahedralize(block);
  TetBlock holed = tets;
  holed.tets.clear();
  for (size_t t = 0; t < tets.tets.size(); ++t)
    if (tets.tet_cell[t] != hole_cell) holed.tets.push_back(tets.tets[t]);
  REQUIRE(holed.tets.size() + 6 >= tets.tets.size());
  const StepArrays step = step_of(holed, 4);
  Renderer renderer;
  renderer.set_step(step.view());
  const Box3f box{{0, 0, 0}, {1, 1, 1}};
  const Box3f hole{{0.25f, 0.5f, 0.25f}, {0.5f, 0.75f, 0.5f}};
  const std::vector<CameraView> cams = {
      make_camera_view({-0.75f, 0.125f, 0.35f}, {0.5f, 0.625f, 0.375f}, {0, 0, 1}, 40.0f, 32, 32),
      make_camera_view({1.5f, 1.75f, 1.25f}, {0.375f, 0.625f, 0.375f}, {0, 0, 1}, 30.0f, 32, 32),
  };
  // Multi-pass and the reference match the closed form at every pixel. Single-pass locates its
  // probes by walking from a KD leaf's start cell, which fails behind the hole as behind any
  // concavity (paper 6.2.1), so it under-counts some chords behind it: never over-counts.
  for (size_t c = 0; c < cams.size(); ++c)
    for (Method method : kMethods) {
      const std::string what = "holed block, camera " + std::to_string(c);
      const FrameImage image = renderer.render(cams[c], ramp_settings(method));
      if (method != Method::single_pass) {
        check_against_closed_form(image, cams[c], box, method, what, hole);
        continue;
      }
      INFO(what);
      const Agreement a = compare_closed_form(image, cams[c], box, 2e-4, hole);
      CHECK(a.over == 0);
      CHECK(a.wrong <= a.covered / 5);
      CHECK(image.stats.bound_hits == 0);
      CHECK(all_finite(image));
    }
  // One ray straight through the hole, along x.
  const Vec3f origin{-1.0f, 0.625f, 0.375f};
  const Vec3f dir{1.0f, 0.0f, 0.0f};
  const double want = closed_form_alpha(Ray{origin, dir}, box, hole);
  REQUIRE(want < closed_form_alpha(Ray{origin, dir}, box) - 0.01);  // the hole shows
  for (Method method : kMethods) {
    INFO("ray through the hole, method " << method_name(method));
    const FrameImage image = renderer.render(one_ray(origin, dir), ramp_settings(method));
    CHECK(image.stats.bound_hits == 0);
    if (method == Method::single_pass) {
      CHECK(image.rgba[0].w <= want + 2e-4);
      CHECK(image.rgba[0].w >= want - 0.05);
    } else {
      CHECK(image.rgba[0].w == Approx(want).margin(method == Method::reference ? 5e-3 : 2e-4));
    }
  }
}

TEST_CASE("very small, very large and far-from-origin scenes render the same picture",
          "[stability]") {
  // The hybrid fixture scaled by 1e-3 and 1e3, and moved 1e5 away from the origin (float
  // coordinates then keep about 1e-2 of a unit cell). Each method must give its own picture of the
  // original scene (the extinction scaled with the scene) and stay within 40 dB of the
  // transformed scene's reference, as on the original.
  const CameraView original_cam = hybrid_camera(32);
  Renderer original_renderer;
  const StepArrays original = hybrid_fixture();
  original_renderer.set_step(original.view());
  struct Case {
    const char* what;
    float scale;
    Vec3f offset;
    double min_psnr_vs_original;
  };
  const std::vector<Case> cases = {
      {"scale 1e-3", 1e-3f, {0, 0, 0}, 55.0},
      {"scale 1e3", 1e3f, {0, 0, 0}, 55.0},
      {"offset 1e5", 1.0f, {1e5f, -1e5f, 1e5f}, 55.0},
      {"scale 1e3, offset 1e5", 1e3f, {1e5f, 1e5f, -1e5f}, 55.0},
  };
  for (const Case& c : cases) {
    const StepArrays step = transformed_hybrid(c.scale, c.offset);
    Renderer renderer;
    renderer.set_step(step.view());
    const CameraView cam =
        make_camera_view(Vec3f{8.0f, -5.0f, 6.0f} * c.scale + c.offset,
                         Vec3f{1.5f, 1.5f, 1.5f} * c.scale + c.offset, {0, 0, 1}, 40.0f, 32, 32);
    const FrameImage reference = renderer.render(cam, scaled_settings(Method::reference, c.scale));
    for (Method method : kMethods) {
      INFO(c.what << ", method " << method_name(method));
      const FrameImage image = renderer.render(cam, scaled_settings(method, c.scale));
      const FrameImage base = original_renderer.render(original_cam, hybrid_settings(method));
      const double vs_original = psnr(image, base);
      const double vs_reference = psnr(image, reference);
      WARN(c.what << ", " << method_name(method) << ": PSNR " << vs_original
                  << " dB vs the original scene, " << vs_reference << " dB vs its reference");
      CHECK(image.stats.bound_hits == 0);
      CHECK(all_finite(image));
      CHECK(vs_original > c.min_psnr_vs_original);
      if (method != Method::reference) CHECK(vs_reference > 40.0);
    }
  }
}

TEST_CASE("infinite field values are transparent and counted; never a NaN pixel", "[stability]") {
  // +inf and -inf on near-body vertices (values and gradients) and -inf in the AMR: each sample
  // or segment touching one adds nothing and is counted, as NaN is (test_render_methods.cpp);
  // no pixel is NaN or infinite and none becomes more opaque than the clean image.
  StepArrays step = hybrid_fixture();
  const CameraView cam = hybrid_camera(24);
  Renderer renderer;
  renderer.set_step(step.view());
  std::vector<FrameImage> clean;
  for (Method method : kMethods) clean.push_back(renderer.render(cam, hybrid_settings(method)));
  for (size_t v = 0; v < step.vertex_values.size(); v += 4) {
    step.vertex_values[v] = (v / 4) % 2 ? INFINITY : -INFINITY;
    step.vertex_gradients[v] = {INFINITY, -INFINITY, 0.0f};
  }
  for (size_t i = 3; i < step.amr_values.size(); i += 7) step.amr_values[i] = -INFINITY;
  renderer.set_step(step.view());
  for (size_t m = 0; m < std::size(kMethods); ++m) {
    INFO("method " << method_name(kMethods[m]));
    const FrameImage image = renderer.render(cam, hybrid_settings(kMethods[m]));
    CHECK(image.stats.nan_samples > 100);
    CHECK(image.stats.bound_hits == 0);
    CHECK(all_finite(image));
    for (float d : image.depth) CHECK(!std::isnan(d));
    int more_opaque = 0;
    for (size_t i = 0; i < image.rgba.size(); ++i)
      if (image.rgba[i].w > clean[m].rgba[i].w + 0.05f) ++more_opaque;
    CHECK(more_opaque == 0);
  }
}
