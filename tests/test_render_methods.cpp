// The three methods on small fixtures built in code: overlapping blocks rendered once, the
// camera inside the domain and inside near-body blocks, a non-convex boundary with re-entry,
// NaN values, and single-pass and multi-pass against the reference on a hybrid step.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "core/error.h"
#include "inspect/inspect_slice.h"
#include "kernels/amr_sample.h"
#include "render/backend.h"
#include "render_fixtures.h"

using namespace hv;
using namespace hv::test;

namespace {

float ramp_field(const Vec3f& p) {
  return 0.1f + 0.15f * p.x + 0.1f * p.y + 0.05f * p.z;
}

// Constant colour, extinction 2 s: the opacity of a chord is 1 - exp(-int 2 s dt), closed form
// for the linear ramp_field piece by piece.
RenderSettings ramp_settings(Method method) {
  RenderSettings settings = settings_for(method, 0.0f, 1.0f, 2, [](float s) {
    return Vec4f{0.8f, 0.5f, 0.2f, 2.0f * s};
  });
  settings.reference_step = 2e-3f;
  return settings;
}

// Optical depth of the ray inside the union of disjoint axis-aligned boxes.
double optical_depth(const Ray& ray, const std::vector<Box3f>& boxes) {
  double depth = 0.0;
  for (const Box3f& box : boxes) {
    float t0 = 0.0f, t1 = INFINITY;
    if (!clip_ray_to_box(ray, box, t0, t1) || !(t1 > t0)) continue;
    const double s0 = ramp_field(ray.origin + ray.dir * t0);
    const double s1 = ramp_field(ray.origin + ray.dir * t1);
    depth += (t1 - t0) * 2.0 * 0.5 * (s0 + s1);
  }
  return depth;
}

// Every pixel's opacity (and colour, constant times opacity) against the closed form.
// Returns the number of pixels that differ by more than `margin`.
int count_wrong(const FrameImage& image, const CameraView& cam, const std::vector<Box3f>& boxes,
                double margin, int* covered = nullptr, int* over = nullptr) {
  int wrong = 0;
  for (int py = 0; py < cam.height; ++py) {
    for (int px = 0; px < cam.width; ++px) {
      const double alpha = 1.0 - std::exp(-optical_depth(camera_ray(cam, px, py), boxes));
      const Vec4f got = image.rgba[size_t(py) * cam.width + px];
      if (covered && alpha > 0.01) ++*covered;
      if (std::fabs(got.w - alpha) > margin || std::fabs(got.x - 0.8 * alpha) > margin) ++wrong;
      if (over && (got.w > alpha + margin || got.x > 0.8 * alpha + margin)) ++*over;
    }
  }
  return wrong;
}

}  // namespace

TEST_CASE("two overlapping blocks render the overlap once", "[render][methods]") {
  MeshBuilder mesh;
  mesh.add_grid({0, 0, 0}, {2, 2, 2}, 2, 2, 2, 0);
  mesh.add_grid({1.3f, 0, 0}, {3.3f, 2, 2}, 3, 2, 2, 1);  // other vertices, other cell sizes
  StepArrays step = make_step(mesh, ramp_field);
  build_kd(step, 6);
  Renderer renderer;
  renderer.set_step(step.view());
  // The union is one box: counted once, the opacity is that of the box's chord.
  const std::vector<Box3f> union_box{Box3f{{0, 0, 0}, {3.3f, 2, 2}}};
  for (const Vec3f eye : {Vec3f{-3.0f, -2.5f, 3.5f}, Vec3f{6.0f, 1.0f, 1.2f}}) {
    const CameraView cam = make_camera_view(eye, {1.65f, 1, 1}, {0, 0, 1}, 40.0f, 32, 32);
    for (Method method : {Method::multi_pass, Method::single_pass, Method::reference}) {
      INFO("method " << method_name(method) << " eye " << eye.x);
      const FrameImage image = renderer.render(cam, ramp_settings(method));
      int covered = 0, over = 0;
      const double margin = method == Method::reference ? 5e-3 : 2e-4;
      const int wrong = count_wrong(image, cam, union_box, margin, &covered, &over);
      CHECK(covered > 300);
      CHECK(over == 0);  // the overlap is never counted twice
      // Single-pass too: a block entered in a KD leaf whose start cell lies in the other block
      // (one start cell per leaf, paper 6.2.1) is found through the tetrahedron BVH.
      CHECK(wrong == 0);
      CHECK(image.stats.bound_hits == 0);
      if (method == Method::multi_pass) CHECK(image.stats.max_layers >= 2);
    }
  }
}

TEST_CASE("camera inside a near-body block, and inside two overlapping blocks",
          "[render][methods]") {
  MeshBuilder mesh;
  mesh.add_grid({0, 0, 0}, {2, 2, 2}, 2, 2, 2, 0);
  mesh.add_grid({1.3f, 0, 0}, {3.3f, 2, 2}, 3, 2, 2, 1);
  StepArrays step = make_step(mesh, ramp_field);
  build_kd(step, 6);
  Renderer renderer;
  renderer.set_step(step.view());
  const std::vector<Box3f> union_box{Box3f{{0, 0, 0}, {3.3f, 2, 2}}};
  // In block 0 only; in the overlap of both blocks (and so inside the domain).
  for (const Vec3f eye : {Vec3f{0.6f, 1.1f, 0.9f}, Vec3f{1.6f, 0.8f, 1.1f}}) {
    const CameraView cam = make_camera_view(eye, {3.0f, 1.9f, 0.3f}, {0, 0, 1}, 70.0f, 24, 24);
    for (Method method : {Method::multi_pass, Method::single_pass, Method::reference}) {
      INFO("method " << method_name(method) << " eye " << eye.x);
      const FrameImage image = renderer.render(cam, ramp_settings(method));
      const double margin = method == Method::reference ? 5e-3 : 2e-4;
      int covered = 0, over = 0;
      const int wrong = count_wrong(image, cam, union_box, margin, &covered, &over);
      CHECK(over == 0);
      CHECK(wrong == 0);
      CHECK(image.stats.bound_hits == 0);
    }
  }
}

TEST_CASE("non-convex boundary with re-entry: multi-pass exact, single-pass's miss measured",
          "[render][methods]") {
  // A U in the xz-plane: 3x1x2 unit cubes without the top middle one. Rays along +x through
  // the upper half leave the first arm, cross the gap and re-enter the second.
  MeshBuilder mesh;
  mesh.add_grid({0, 0, 0}, {3, 1, 2}, 3, 1, 2, 0,
                [](int i, int, int k) { return !(i == 1 && k == 1); });
  StepArrays step = make_step(mesh, ramp_field);
  const std::vector<Box3f> cubes{Box3f{{0, 0, 0}, {3, 1, 1}}, Box3f{{0, 0, 1}, {1, 1, 2}},
                                 Box3f{{2, 0, 1}, {3, 1, 2}}};
  const CameraView cam =
      make_camera_view({-4.0f, 0.5f, 1.0f}, {1.5f, 0.5f, 1.0f}, {0, 0, 1}, 20.0f, 32, 32);
  int covered = 0;
  Renderer renderer;
  build_kd(step, 6);
  renderer.set_step(step.view());
  const FrameImage multi = renderer.render(cam, ramp_settings(Method::multi_pass));
  CHECK(count_wrong(multi, cam, cubes, 2e-4, &covered) == 0);
  CHECK(covered > 300);
  CHECK(multi.stats.max_layers == 2);  // the re-entry is its own layer

  // Single-pass locates cells by walking from the KD leaf's start cell; where that walk must
  // leave the block and re-enter (across the gap of the U) it fails, and the re-entered arm is
  // missed: the limitation the paper accepts (6.2.1). Measured here; never an over-count.
  const FrameImage single = renderer.render(cam, ramp_settings(Method::single_pass));
  int over = 0;
  const int single_wrong = count_wrong(single, cam, cubes, 2e-4, nullptr, &over);
  const double single_psnr = psnr(single, multi);
  // bench/speed_accuracy runs this test and reads this line (REENTRY_REPORT): keep its wording.
  WARN("single-pass on the re-entrant U: " << single_wrong << " of " << covered
                                           << " pixels under-counted, PSNR " << single_psnr
                                           << " dB against the exact multi-pass");
  CHECK(over == 0);
  CHECK(single.stats.bound_hits == 0);
  CHECK(single_psnr > 40.0);
}

TEST_CASE("NaN values are transparent and counted; never a NaN pixel", "[render][methods]") {
  StepArrays step = hybrid_fixture();
  const CameraView cam = hybrid_camera(24);
  Renderer renderer;
  renderer.set_step(step.view());
  const FrameImage clean = renderer.render(cam, hybrid_settings(Method::multi_pass));
  CHECK(clean.stats.nan_samples == 0);
  // Poison a third of the near-body vertices (values and gradients) and a slab of AMR samples.
  for (size_t v = 0; v < step.vertex_values.size(); v += 3) {
    step.vertex_values[v] = NAN;
    step.vertex_gradients[v] = {NAN, NAN, NAN};
  }
  for (size_t i = 0; i < step.amr_values.size(); i += 5) step.amr_values[i] = INFINITY;
  renderer.set_step(step.view());
  for (Method method : {Method::multi_pass, Method::single_pass, Method::reference}) {
    INFO("method " << method_name(method));
    const FrameImage image = renderer.render(cam, hybrid_settings(method));
    CHECK(image.stats.nan_samples > 100);
    CHECK(all_finite(image));
    for (float d : image.depth) CHECK(!std::isnan(d));
    // Removing emitters can only make pixels more transparent.
    int more_opaque = 0;
    for (size_t i = 0; i < image.rgba.size(); ++i) {
      if (image.rgba[i].w > clean.rgba[i].w + 0.05f) ++more_opaque;
    }
    CHECK(more_opaque == 0);
  }
  // Everything NaN: a fully transparent image.
  for (float& v : step.vertex_values) v = NAN;
  for (float& v : step.amr_values) v = NAN;
  renderer.set_step(step.view());
  const FrameImage empty = renderer.render(cam, hybrid_settings(Method::multi_pass));
  for (const Vec4f& p : empty.rgba) REQUIRE(p.w == 0.0f);
  CHECK(empty.stats.nan_samples > 1000);
}

TEST_CASE("single-pass and multi-pass against the reference on a hybrid step",
          "[render][methods]") {
  const StepArrays step = hybrid_fixture();
  Renderer renderer;
  renderer.set_step(step.view());
  const CameraView cam = hybrid_camera(40);
  const FrameImage reference = renderer.render(cam, hybrid_settings(Method::reference));
  const FrameImage multi = renderer.render(cam, hybrid_settings(Method::multi_pass));
  const FrameImage single = renderer.render(cam, hybrid_settings(Method::single_pass));
  RenderSettings no_preint = hybrid_settings(Method::multi_pass);
  no_preint.preintegration = false;
  const FrameImage point = renderer.render(cam, no_preint);
  double coverage = 0.0;
  for (const Vec4f& p : reference.rgba) coverage += p.w;
  CHECK(coverage / reference.rgba.size() > 0.2);  // the image is not empty
  const double psnr_multi = psnr(multi, reference), psnr_single = psnr(single, reference);
  WARN("PSNR vs reference: multi-pass " << psnr_multi << " dB, single-pass " << psnr_single
                                        << " dB, multi-pass without pre-integration "
                                        << psnr(point, reference) << " dB");
  // Thresholds: 40 dB (RMSE 0.01 over linear RGBA) for both methods on this fixture.
  CHECK(psnr_multi > 40.0);
  CHECK(psnr_single > 40.0);
  CHECK(multi.stats.bound_hits == 0);
  CHECK(single.stats.bound_hits == 0);
  CHECK(all_finite(multi));
  CHECK(all_finite(single));
}

TEST_CASE("camera inside the AMR domain, outside the near-body grid", "[render][methods]") {
  const StepArrays step = hybrid_fixture();
  Renderer renderer;
  renderer.set_step(step.view());
  const CameraView cam =
      make_camera_view({4.2f, -1.0f, 3.8f}, {1.5f, 1.5f, 1.5f}, {0, 0, 1}, 60.0f, 32, 32);
  REQUIRE(step.domain.contains(cam.origin));
  const FrameImage reference = renderer.render(cam, hybrid_settings(Method::reference));
  const FrameImage multi = renderer.render(cam, hybrid_settings(Method::multi_pass));
  const FrameImage single = renderer.render(cam, hybrid_settings(Method::single_pass));
  WARN("camera in the domain, PSNR vs reference: multi " << psnr(multi, reference) << " dB, single "
                                                         << psnr(single, reference) << " dB");
  CHECK(psnr(multi, reference) > 40.0);
  CHECK(psnr(single, reference) > 40.0);
}

TEST_CASE("renders are deterministic and settings are validated", "[render][methods]") {
  const StepArrays step = hybrid_fixture();
  Renderer renderer;
  renderer.set_step(step.view());
  const CameraView cam = hybrid_camera(16);
  const FrameImage a = renderer.render(cam, hybrid_settings(Method::multi_pass));
  const FrameImage b = renderer.render(cam, hybrid_settings(Method::multi_pass));
  for (size_t i = 0; i < a.rgba.size(); ++i) REQUIRE(a.rgba[i] == b.rgba[i]);
  RenderSettings bad = hybrid_settings(Method::multi_pass);
  bad.transfer_function.resize(1);
  CHECK_THROWS_AS(renderer.render(cam, bad), hv::Error);
  bad = hybrid_settings(Method::multi_pass);
  bad.tf_max = bad.tf_min;
  CHECK_THROWS_AS(renderer.render(cam, bad), hv::Error);
  bad = hybrid_settings(Method::multi_pass);
  bad.fine_samples_per_voxel = 0.0f;
  CHECK_THROWS_AS(renderer.render(cam, bad), hv::Error);
  // Single-pass needs the KD stage 2.
  StepArrays no_kd = hybrid_fixture();
  no_kd.kd_nodes = {KdNode{0.0f, KdNode::pack(KdNode::kLeaf, 0), -1}};
  Renderer other;
  other.set_step(no_kd.view());
  CHECK_THROWS_AS(other.render(cam, hybrid_settings(Method::single_pass)), hv::Error);
}

TEST_CASE("multi-pass run pass by pass over the image (as the GPU launches it) equals the CPU",
          "[render][methods]") {
  // The frame driver's per-pass launch (every pixel peels one layer per pass, the paper's
  // structure and the GPU's default) against the CPU's default, each pixel's whole loop at once.
  const StepArrays step = hybrid_fixture();
  const CameraView cam = hybrid_camera(24);
  const RenderSettings settings = hybrid_settings(Method::multi_pass);
  Renderer whole;
  whole.set_step(step.view());
  const FrameImage cpu = whole.render(cam, settings);
  Renderer per_pass(DeviceOptions{Device::cpu, std::nullopt, MultiPassLaunch::per_pass});
  per_pass.set_step(step.view());
  const FrameImage passes = per_pass.render(cam, settings);
  CHECK(passes.stats.max_layers >= 2);  // the two overlapping blocks are two layers somewhere
  CHECK(passes.stats.steps == cpu.stats.steps);
  CHECK(passes.stats.bound_hits == 0);
  REQUIRE(passes.rgba.size() == cpu.rgba.size());
  size_t differ = 0;
  for (size_t i = 0; i < cpu.rgba.size(); ++i) {
    const bool same_depth = passes.depth[i] == cpu.depth[i] ||
                            (std::isinf(passes.depth[i]) && std::isinf(cpu.depth[i]));
    if (!(passes.rgba[i] == cpu.rgba[i]) || !same_depth) ++differ;
  }
  CHECK(differ == 0);

  // The peel bound counts the same rays as bound hits in both launches.
  const PreparedFrame frame = whole.prepare(cam, settings);  // its spans' storage
  RenderParams bounded = frame.params;
  bounded.max_walk_steps = 1;  // every ray that peels a layer reaches the bound
  FrameImage a, b;
  make_cpu_backend({Device::cpu, std::nullopt, MultiPassLaunch::one_kernel})
      ->render(bounded, Method::multi_pass, a);
  make_cpu_backend({Device::cpu, std::nullopt, MultiPassLaunch::per_pass})
      ->render(bounded, Method::multi_pass, b);
  CHECK(a.stats.bound_hits > 0);
  CHECK(b.stats.bound_hits == a.stats.bound_hits);
}

TEST_CASE("skipping the shading of clear AMR segments changes no pixel", "[render][methods]") {
  // Zero extinction below 0.35 and above 0.75 of the fixture's values, shading on: the AMR
  // march skips the gradients of segments there. Against the same frame with no clear range
  // claimed (every sample shaded), every pixel and depth must be bit-identical.
  const StepArrays step = hybrid_fixture();
  RenderSettings settings = settings_for(Method::multi_pass, 0.0f, 1.0f, 21, [](float s) {
    const float w = s < 0.35f || s > 0.75f ? 0.0f : 3.0f * (s - 0.3f);
    return Vec4f{s, 1.0f - s, 0.5f, w};
  });
  settings.lighting.enabled = true;
  for (const Method method : {Method::multi_pass, Method::single_pass, Method::reference}) {
    settings.method = method;
    for (const bool pre : {true, false}) {
      settings.preintegration = pre;
      Renderer renderer;
      renderer.set_step(step.view());
      const PreparedFrame frame = renderer.prepare(hybrid_camera(40), settings);
      REQUIRE(frame.params.tf.clear_below == 6.0f);   // entries 0..6: values up to 0.3
      REQUIRE(frame.params.tf.clear_above == 16.0f);  // entries 16..20: values from 0.8
      FrameImage skipped, shaded;
      const std::unique_ptr<Backend> cpu = make_cpu_backend({});
      // Without bricks: their skipping (tested below) would take fewer steps.
      RenderParams params = frame.params;
      params.step.brick_starts = {};
      params.step.brick_ranges = {};
      cpu->render(params, method, skipped);
      RenderParams every = params;
      every.tf.clear_below = TfView{}.clear_below;
      every.tf.clear_above = TfView{}.clear_above;
      cpu->render(every, method, shaded);
      REQUIRE(skipped.rgba.size() == shaded.rgba.size());
      size_t covered = 0, differ = 0;
      for (size_t i = 0; i < skipped.rgba.size(); ++i) {
        const Vec4f a = skipped.rgba[i], b = shaded.rgba[i];
        if (a.x != b.x || a.y != b.y || a.z != b.z || a.w != b.w ||
            !(skipped.depth[i] == shaded.depth[i] ||
              (std::isinf(skipped.depth[i]) && std::isinf(shaded.depth[i]))))
          ++differ;
        if (a.w > 0.05f) ++covered;
      }
      INFO(method_name(method) << (pre ? " pre-integrated" : " point samples"));
      CHECK(differ == 0);
      CHECK(covered > skipped.rgba.size() / 10);  // the clear ranges are not all there is
      CHECK(skipped.stats.steps == shaded.stats.steps);
    }
  }
}

namespace {

double chord(const Ray& ray, const Box3f& box) {
  float t0 = 0.0f, t1 = INFINITY;
  if (!clip_ray_to_box(ray, box, t0, t1) || !(t1 > t0)) return 0.0;
  return double(t1) - double(t0);
}

}  // namespace

TEST_CASE("the finest block wins where blocks overlap: a fine block inside a coarse one",
          "[render][methods][overlap]") {
  const StepArrays both = fine_in_coarse_step(false), fine = fine_in_coarse_step(true);
  Renderer renderer, alone;
  renderer.set_step(both.view());
  alone.set_step(fine.view());
  for (const Vec3f eye : {Vec3f{-3.0f, -2.5f, 3.5f}, Vec3f{1.4f, 1.6f, 1.5f}}) {
    const CameraView cam =
        make_camera_view(eye, {1.5f, 1.5f, 1.55f}, {0, 0, 1}, eye.x < 0 ? 40.0f : 60.0f, 32, 32);
    for (Method method : {Method::multi_pass, Method::single_pass, Method::reference}) {
      INFO("method " << method_name(method) << ", eye " << eye.x);
      // Extinction 2 s: the optical depth is 2 (0.2 (coarse chord - fine chord) + 0.8 fine
      // chord) with the fine block's values inside it, 2 (0.2 coarse chord) with the coarse's.
      RenderSettings settings = ramp_settings(method);
      const FrameImage image = renderer.render(cam, settings);
      int wrong = 0, inside = 0;
      for (int py = 0; py < cam.height; ++py) {
        for (int px = 0; px < cam.width; ++px) {
          const Ray ray = camera_ray(cam, px, py);
          const double lc = chord(ray, kCoarseBlockBox), lf = chord(ray, kFineBlockBox);
          const double alpha = 1.0 - std::exp(-2.0 * (0.2 * (lc - lf) + 0.8 * lf));
          const float got = image.rgba[size_t(py) * cam.width + px].w;
          inside += lf > 0.1;
          wrong += std::fabs(got - alpha) > (method == Method::reference ? 5e-3 : 2e-4);
        }
      }
      CHECK(inside > 100);
      // Single-pass too: a sample its leaf's start cell cannot reach by walking (it lies in
      // the other block) is located through the tetrahedron BVH.
      CHECK(wrong == 0);
      CHECK(image.stats.bound_hits == 0);
      // With the coarse values transparent, the image is the fine block's alone.
      settings = settings_for(method, 0.2f, 1.0f, 2, [](float s) {
        return Vec4f{0.8f, 0.5f, 0.2f, 2.5f * (s - 0.2f)};
      });
      settings.reference_step = 2e-3f;
      const FrameImage with_coarse = renderer.render(cam, settings);
      const FrameImage fine_alone = alone.render(cam, settings);
      CHECK(psnr(with_coarse, fine_alone) > 60.0);
    }
  }
}

TEST_CASE("a slice shows the finest block's values where blocks overlap",
          "[render][methods][overlap][inspect]") {
  const StepArrays both = fine_in_coarse_step(false);
  const SliceImage slice = render_slice(both.view(), SlicePlane{2, 1.45f}, 120);
  int fine = 0, coarse = 0;
  for (int y = 0; y < slice.height; ++y) {
    for (int x = 0; x < slice.field_width; ++x) {
      const Vec3f p = slice.pixel_position(x, y, 1.45f, 2);
      const float v = slice.values[size_t(y) * slice.field_width + x];
      if (kFineBlockBox.contains(p)) {
        CHECK(v == Approx(0.8f));
        ++fine;
      } else if (kCoarseBlockBox.contains(p)) {
        CHECK(v == Approx(0.2f));
        ++coarse;
      }
    }
  }
  CHECK(fine > 1000);
  CHECK(coarse > 1000);
}

TEST_CASE("AMR bricks bound every value sampled inside them; a NaN makes a brick unskippable",
          "[render][methods]") {
  StepArrays step = hybrid_fixture(2);
  REQUIRE(step.brick_starts.size() == step.patches.size());
  const AmrPatchView& patch = step.patches[1];
  uint64_t expected = 0;
  for (const AmrPatchView& p : step.patches)
    expected += uint64_t(amr_bricks_along(p.dims[0])) * amr_bricks_along(p.dims[1]) *
                amr_bricks_along(p.dims[2]);
  REQUIRE(step.brick_ranges.size() == expected);
  const StepView view = step.view();
  // Positions over (and beyond) the patch's sample grid, on brick sides included.
  size_t checked = 0;
  const Vec3f lo = patch.origin - patch.spacing,
              hi = patch.origin +
                   Vec3f{float(patch.dims[0]), float(patch.dims[1]), float(patch.dims[2])} *
                       patch.spacing.x;
  for (int k = 0; k <= 40; ++k)
    for (int j = 0; j <= 40; ++j)
      for (int i = 0; i <= 40; ++i) {
        const Vec3f p = lo + (hi - lo) * Vec3f{i / 40.0f, j / 40.0f, k / 40.0f};
        const float s = amr_sample_linear(view, patch, p);
        const AmrBrick brick = amr_brick_at(view, 1, p);
        CHECK(brick.box.contains(p));
        // (within the lerps' rounding)
        if (!(s >= brick.range.lo - 1e-6f && s <= brick.range.hi + 1e-6f))
          FAIL_CHECK("value " << s << " outside its brick [" << brick.range.lo << ", "
                              << brick.range.hi << "]");
        ++checked;
      }
  CHECK(checked == 41 * 41 * 41);
  // A NaN sample: the bricks holding it (up to eight, on a corner) span everything.
  const int32_t i = 4, j = 4, k = 4;  // on the sides of bricks 0 and 1 along every axis
  step.amr_values[patch.sample_offset + i + patch.dims[0] * (j + patch.dims[1] * k)] = NAN;
  fill_amr_bricks(step);
  int unbounded = 0;
  for (uint32_t b = step.brick_starts[1]; b < step.brick_ranges.size(); ++b)
    if (std::isinf(step.brick_ranges[b].lo) && std::isinf(step.brick_ranges[b].hi)) ++unbounded;
  CHECK(unbounded == 8);
}

TEST_CASE("the march's stencil gradient equals the six-sample central differences",
          "[render][methods]") {
  const StepArrays step = hybrid_fixture(2);
  RenderParams params;
  params.step = step.view();
  size_t stencil = 0, fallback = 0;
  for (int32_t patch_id = 0; patch_id < 2; ++patch_id) {
    const AmrPatchView& patch = step.patches[patch_id];
    const Vec3f lo = patch.bounds.lo - patch.spacing * 2.0f,
                hi = patch.bounds.hi + patch.spacing * 2.0f;
    for (int k = 0; k <= 23; ++k)
      for (int j = 0; j <= 23; ++j)
        for (int i = 0; i <= 23; ++i) {
          const Vec3f p = lo + (hi - lo) * Vec3f{i / 23.0f, j / 23.0f, k / 23.0f};
          const Vec3f six = amr_gradient<AmrStorage::linear>(params, patch_id, p);
          Vec3f g;
          if (amr_gradient_stencil(params.step, patch, p, g)) {
            ++stencil;
            for (int a = 0; a < 3; ++a)
              if (!(std::fabs(g[a] - six[a]) <= 1e-4f * (1.0f + std::fabs(six[a]))))
                FAIL_CHECK("axis " << a << ": stencil " << g[a] << ", six samples " << six[a]);
          } else {
            ++fallback;
          }
          const Vec3f used = amr_march_gradient<AmrStorage::linear>(params, patch_id, p);
          CHECK(length(used - six) <= 1e-4f * (1.0f + length(six)));
        }
  }
  CHECK(stencil > 10000);  // most positions are inside
  CHECK(fallback > 1000);  // the border ones fall back
}

TEST_CASE("empty-space skipping over clear AMR bricks changes no pixel and saves steps",
          "[render][methods]") {
  // Zero extinction below 0.45 and above 0.65: the AMR march jumps over bricks whose values all
  // lie there. Against the same frame without bricks (every step taken), every pixel and depth
  // must be bit-identical, with fewer steps.
  const StepArrays step = hybrid_fixture(2);
  RenderSettings settings = settings_for(Method::multi_pass, 0.0f, 1.0f, 21, [](float s) {
    const float w = s < 0.45f || s > 0.65f ? 0.0f : 3.0f * (s - 0.4f);
    return Vec4f{s, 1.0f - s, 0.5f, w};
  });
  for (const bool light : {false, true}) {
    settings.lighting.enabled = light;
    for (const Method method : {Method::multi_pass, Method::single_pass}) {
      settings.method = method;
      Renderer renderer;
      renderer.set_step(step.view());
      const PreparedFrame frame = renderer.prepare(hybrid_camera(48), settings);
      FrameImage skipped, full;
      const std::unique_ptr<Backend> cpu = make_cpu_backend({});
      cpu->render(frame.params, method, skipped);
      RenderParams every = frame.params;
      every.step.brick_starts = {};
      every.step.brick_ranges = {};
      cpu->render(every, method, full);
      REQUIRE(skipped.rgba.size() == full.rgba.size());
      size_t covered = 0, differ = 0;
      for (size_t p = 0; p < skipped.rgba.size(); ++p) {
        const Vec4f a = skipped.rgba[p], b = full.rgba[p];
        if (a.x != b.x || a.y != b.y || a.z != b.z || a.w != b.w ||
            !(skipped.depth[p] == full.depth[p] ||
              (std::isinf(skipped.depth[p]) && std::isinf(full.depth[p]))))
          ++differ;
        if (a.w > 0.05f) ++covered;
      }
      INFO(method_name(method) << (light ? " lit" : " unlit") << ": steps " << skipped.stats.steps
                               << " against " << full.stats.steps);
      CHECK(differ == 0);
      CHECK(covered > skipped.rgba.size() / 10);
      CHECK(double(skipped.stats.steps) < 0.9 * double(full.stats.steps));
    }
  }
}

TEST_CASE("constant-step tables change a frame by their interpolation error only",
          "[render][methods][step_table]") {
  // The AMR march's regular steps from 256-node tables against the same frames
  // integrated exactly (size 0): the tables must be used (the frames differ) and agree within
  // their error; an 8-node table's error must show, so a wrong table cannot pass.
  const StepArrays step = hybrid_fixture(2);
  RenderSettings settings = settings_for(Method::multi_pass, 0.0f, 1.0f, 64, [](float s) {
    return Vec4f{s, 0.3f + 0.5f * std::sin(7.0f * s) * std::sin(7.0f * s), 1.0f - s,
                 0.2f + 2.5f * s * s};
  });
  // Long steps (two voxels) so that a segment's values span much of the function, where a
  // table with its front and back values exchanged is far from exact.
  settings.fine_samples_per_voxel = settings.coarse_samples_per_voxel = 0.5f;
  const CameraView cam = hybrid_camera(48);
  for (const bool light : {false, true}) {
    settings.lighting.enabled = light;
    for (const Method method : {Method::multi_pass, Method::single_pass}) {
      settings.method = method;
      Renderer renderer;
      renderer.set_step(step.view());
      settings.step_table_size = 0;
      const FrameImage exact = renderer.render(cam, settings);
      settings.step_table_size = 256;
      const FrameImage tabled = renderer.render(cam, settings);
      settings.step_table_size = 8;
      const FrameImage coarse = renderer.render(cam, settings);
      size_t differ = 0, covered = 0;
      for (size_t p = 0; p < exact.rgba.size(); ++p) {
        if (!(exact.rgba[p] == tabled.rgba[p])) ++differ;
        if (exact.rgba[p].w > 0.05f) ++covered;
      }
      const double db = psnr(tabled, exact), coarse_db = psnr(coarse, exact);
      WARN(method_name(method) << (light ? " lit" : " unlit") << ": tables " << db
                               << " dB from exact integration, 8 nodes " << coarse_db << " dB");
      CHECK(covered > exact.rgba.size() / 10);
      CHECK(differ > exact.rgba.size() / 20);
      CHECK(db > 60.0);
      CHECK(coarse_db < db - 15.0);
      // The same segments, but for a few rays that end (opaque) a step earlier or later.
      CHECK(std::fabs(double(tabled.stats.steps) - double(exact.stats.steps)) <
            1e-4 * double(exact.stats.steps));
      CHECK(all_finite(tabled));
    }
  }
}
