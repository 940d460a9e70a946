// Direct tests of the kernels that the whole-render tests reach only through an image: the
// KD-tree walk and its stack repair (kd_traverse.h), the AMR samplers (amr_sample.h), the
// BVH queries (bvh.h) and the AMR march (ray_amr.h), each against a simple reference.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>
#include <vector>

#include "kernels/amr_sample.h"
#include "kernels/bvh.h"
#include "kernels/kd_traverse.h"
#include "kernels/ray_amr.h"
#include "render/bvh_build.h"
#include "render_fixtures.h"

using namespace hv;
using namespace hv::test;

namespace {

// The leaf holding p, by descent from the root (the reference for the walk).
int32_t leaf_at(const StepView& step, const Vec3f& p) {
  int32_t node = 0;
  while (!step.kd_nodes[node].is_leaf()) {
    const KdNode n = step.kd_nodes[node];
    node = n.child_or_tet + (p[n.axis()] < n.split ? 0 : 1);
  }
  return node;
}

struct LeafSpan {
  int32_t leaf;
  float t_near, t_far;
};

// Every leaf the rest of a traversal yields.
std::vector<LeafSpan> drain(const StepView& step, const Ray& ray, KdTraversal& trav) {
  std::vector<LeafSpan> leaves;
  LeafSpan s{};
  while (kd_next_leaf(step.kd_nodes, ray, trav, s.leaf, s.t_near, s.t_far)) leaves.push_back(s);
  return leaves;
}

Ray random_ray(std::mt19937& rng, const Box3f& around) {
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  Ray ray;
  const Vec3f size = around.hi - around.lo;
  ray.origin = around.lo - size * 0.5f + Vec3f{u(rng), u(rng), u(rng)} * size * 2.0f;
  Vec3f d{u(rng) - 0.5f, u(rng) - 0.5f, u(rng) - 0.5f};
  if (length(d) < 1e-3f) d = {1, 0, 0};
  ray.dir = normalize(d);
  return ray;
}

// The leaves over [t0, t1] must follow each other without gap or overlap, and the middle of
// each must lie in it.
void check_leaf_sequence(const StepView& step, const Ray& ray, const std::vector<LeafSpan>& leaves,
                         float t0, float t1) {
  REQUIRE(!leaves.empty());
  const float eps = 1e-5f * (1.0f + std::abs(t1));
  CHECK(leaves.front().t_near == Approx(t0).margin(eps));
  CHECK(leaves.back().t_far == Approx(t1).margin(eps));
  for (size_t i = 0; i < leaves.size(); ++i) {
    const LeafSpan& s = leaves[i];
    CHECK(s.t_near < s.t_far);
    if (i > 0) CHECK(s.t_near == Approx(leaves[i - 1].t_far).margin(eps));
    const Vec3f mid = ray.origin + ray.dir * (0.5f * (s.t_near + s.t_far));
    if (s.t_far - s.t_near > 1e-3f) CHECK(leaf_at(step, mid) == s.leaf);
  }
}

// A single patch of dims n over [origin, origin + (n-1) spacing] with values from `f`.
struct OnePatch {
  StepArrays arrays;
  RenderParams params;
  template <typename F>
  OnePatch(Vec3f origin, Vec3f spacing, std::array<int32_t, 3> n, F&& f, int32_t level = 0) {
    AmrPatchView patch{};
    patch.origin = origin;
    patch.spacing = spacing;
    for (int a = 0; a < 3; ++a) patch.dims[a] = n[a];
    patch.level = level;
    patch.sample_offset = 0;
    patch.bounds =
        Box3f{origin, origin + Vec3f{float(n[0] - 1), float(n[1] - 1), float(n[2] - 1)} * spacing};
    for (int k = 0; k < n[2]; ++k)
      for (int j = 0; j < n[1]; ++j)
        for (int i = 0; i < n[0]; ++i)
          arrays.amr_values.push_back(
              f(i, j, k, origin + Vec3f{float(i), float(j), float(k)} * spacing));
    arrays.patches.push_back(patch);
    arrays.domain = patch.bounds;
    params.step = arrays.view();
  }
};

}  // namespace

TEST_CASE("the KD walk yields the leaves a ray crosses, in order, without gaps",
          "[kernels][kd_traverse]") {
  const StepArrays arrays = hybrid_fixture();
  const StepView step = arrays.view();
  std::mt19937 rng(7);
  int crossing = 0;
  for (int r = 0; r < 400; ++r) {
    const Ray ray = random_ray(rng, step.domain);
    float t0 = 0.0f, t1 = INFINITY;
    if (!clip_ray_to_box(ray, step.domain, t0, t1) || !(t1 - t0 > 1e-3f)) continue;
    ++crossing;
    KdTraversal trav;
    kd_begin(trav, t0, t1);
    const std::vector<LeafSpan> leaves = drain(step, ray, trav);
    check_leaf_sequence(step, ray, leaves, t0, t1);
    CHECK(trav.overflowed == 0);
  }
  CHECK(crossing > 100);
}

TEST_CASE("kd_resume_at continues the walk exactly where the ray left the near-body grid",
          "[kernels][kd_traverse]") {
  const StepArrays arrays = hybrid_fixture();
  const StepView step = arrays.view();
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  int resumed = 0;
  for (int r = 0; r < 300; ++r) {
    const Ray ray = random_ray(rng, step.domain);
    float t0 = 0.0f, t1 = INFINITY;
    if (!clip_ray_to_box(ray, step.domain, t0, t1) || !(t1 - t0 > 1e-2f)) continue;
    KdTraversal whole;
    kd_begin(whole, t0, t1);
    const std::vector<LeafSpan> all = drain(step, ray, whole);
    // Stop the walk at leaf i, as single-pass does when it enters the grid there, and resume
    // at a point in that leaf or beyond it (the walk through the tetrahedra may pass several).
    const size_t i = size_t(u(rng) * float(all.size())) % all.size();
    const float t_end = r % 2 == 0 ? all[i].t_far : t1;  // half the time in leaf i itself
    const float t_resume = all[i].t_near + u(rng) * (t_end - all[i].t_near);
    KdTraversal trav;
    kd_begin(trav, t0, t1);
    LeafSpan s{};
    for (size_t k = 0; k <= i; ++k)
      REQUIRE(kd_next_leaf(step.kd_nodes, ray, trav, s.leaf, s.t_near, s.t_far));
    REQUIRE(s.leaf == all[i].leaf);
    kd_resume_at(trav, s.leaf, s.t_far, t_resume);
    const std::vector<LeafSpan> rest = drain(step, ray, trav);
    if (!(t1 - t_resume > 1e-4f)) continue;
    ++resumed;
    // What is left: the leaves of the whole walk that end after t_resume, the first cut there.
    std::vector<LeafSpan> want;
    for (const LeafSpan& a : all)
      if (a.t_far > t_resume) want.push_back(a);
    REQUIRE(!want.empty());
    want.front().t_near = t_resume;
    if (!rest.empty() && !want.empty() && rest.front().leaf != want.front().leaf &&
        want.front().t_far - t_resume < 1e-5f)
      want.erase(want.begin());  // t_resume on a leaf boundary, up to rounding
    REQUIRE(rest.size() == want.size());
    for (size_t k = 0; k < rest.size(); ++k) {
      CHECK(rest[k].leaf == want[k].leaf);
      CHECK(rest[k].t_near == Approx(want[k].t_near).margin(1e-5));
      CHECK(rest[k].t_far == Approx(want[k].t_far).margin(1e-5));
    }
  }
  CHECK(resumed > 50);
}

TEST_CASE("kd_resume_at past the end of the tree leaves nothing to walk",
          "[kernels][kd_traverse]") {
  const StepArrays arrays = hybrid_fixture();
  const StepView step = arrays.view();
  const Ray ray{{-3.0f, 0.3f, 0.2f}, normalize(Vec3f{1.0f, 0.1f, 0.05f})};
  float t0 = 0.0f, t1 = INFINITY;
  REQUIRE(clip_ray_to_box(ray, step.domain, t0, t1));
  KdTraversal trav;
  kd_begin(trav, t0, t1);
  LeafSpan s{};
  REQUIRE(kd_next_leaf(step.kd_nodes, ray, trav, s.leaf, s.t_near, s.t_far));
  kd_resume_at(trav, s.leaf, s.t_far, t1 + 1.0f);
  CHECK(drain(step, ray, trav).empty());
}

TEST_CASE("amr_sample_linear is trilinear interpolation of the samples, clamped to the grid",
          "[kernels][amr_sample]") {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> value(-1.0f, 1.0f);
  std::vector<float> v;
  const OnePatch one({0.5f, -1.0f, 2.0f}, {0.25f, 0.5f, 1.0f}, {5, 4, 3},
                     [&](int, int, int, Vec3f) {
                       v.push_back(value(rng));
                       return v.back();
                     });
  const AmrPatchView& patch = one.arrays.patches[0];
  // The reference, in double, straight from the definition.
  const auto trilinear = [&](Vec3f p) {
    double f[3];
    int i[3];
    for (int a = 0; a < 3; ++a) {
      double x = (double(p[a]) - patch.origin[a]) / patch.spacing[a];
      x = std::clamp(x, 0.0, double(patch.dims[a] - 1));
      i[a] = std::min(int(x), patch.dims[a] - 2);
      f[a] = x - i[a];
    }
    double sum = 0.0;
    for (int c = 0; c < 8; ++c) {
      const int di = c & 1, dj = (c >> 1) & 1, dk = (c >> 2) & 1;
      const double w = (di ? f[0] : 1 - f[0]) * (dj ? f[1] : 1 - f[1]) * (dk ? f[2] : 1 - f[2]);
      sum += w * v[size_t(i[0] + di + 5 * (i[1] + dj + 4 * (i[2] + dk)))];
    }
    return sum;
  };
  std::uniform_real_distribution<float> u(-0.3f, 1.3f);
  for (int n = 0; n < 2000; ++n) {
    const Vec3f p =
        patch.bounds.lo + Vec3f{u(rng), u(rng), u(rng)} * (patch.bounds.hi - patch.bounds.lo);
    CHECK(amr_sample_linear(one.params.step, patch, p) == Approx(trilinear(p)).margin(2e-6));
  }
  // Exactly the samples at the sample points.
  CHECK(amr_sample_linear(one.params.step, patch, patch.origin) == v[0]);
  CHECK(amr_sample_linear(one.params.step, patch, patch.bounds.hi) == v.back());
}

TEST_CASE("amr_sample_linear on a patch one sample thick ignores that axis",
          "[kernels][amr_sample]") {
  const OnePatch one({0, 0, 0}, {1, 1, 1}, {3, 1, 2},
                     [](int i, int, int k, Vec3f) { return float(i + 10 * k); });
  const AmrPatchView& patch = one.arrays.patches[0];
  for (float y : {-5.0f, 0.0f, 0.4f, 7.0f}) {
    CHECK(amr_sample_linear(one.params.step, patch, {1.5f, y, 0.25f}) == Approx(4.0f));
  }
}

TEST_CASE("amr_gradient of an affine field is its slope; amr_step follows the level",
          "[kernels][amr_sample]") {
  const Vec3f slope{0.7f, -1.3f, 2.1f};
  const OnePatch one({-1, -1, -1}, {0.2f, 0.25f, 0.5f}, {11, 9, 5},
                     [&](int, int, int, Vec3f p) { return 0.3f + dot(slope, p); });
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int n = 0; n < 200; ++n) {
    // Interior points, a spacing away from the border (central differences clamp there).
    const Vec3f p = Vec3f{-0.5f, -0.5f, -0.5f} + Vec3f{u(rng), u(rng), u(rng)};
    const Vec3f g = amr_gradient<AmrStorage::linear>(one.params, 0, p);
    CHECK(g.x == Approx(slope.x).margin(2e-4));
    CHECK(g.y == Approx(slope.y).margin(2e-4));
    CHECK(g.z == Approx(slope.z).margin(2e-4));
    CHECK(amr_sample<AmrStorage::linear>(one.params, 0, p) ==
          Approx(0.3f + dot(slope, p)).margin(1e-5));
  }
  RenderParams params = one.params;
  AmrPatchView patch = one.arrays.patches[0];  // smallest spacing 0.2
  params.coarse_samples_per_voxel = 10.0f;
  params.fine_samples_per_voxel = 2.0f;
  params.max_level = 2;
  patch.level = 0;
  CHECK(amr_step(params, patch) == Approx(0.02f));
  patch.level = 1;
  CHECK(amr_step(params, patch) == Approx(0.2f / 6.0f));
  patch.level = 2;
  CHECK(amr_step(params, patch) == Approx(0.1f));
  params.max_level = 0;
  patch.level = 0;
  CHECK(amr_step(params, patch) == Approx(0.1f));  // one level: the fine rate
}

TEST_CASE("amr_patch_at finds the finest patch at a point, with and without the KD-tree",
          "[kernels][amr_sample]") {
  StepArrays arrays = hybrid_fixture();
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-2.5f, 5.5f);
  for (bool with_tree : {true, false}) {
    if (!with_tree) arrays.kd_nodes.clear();
    const StepView step = arrays.view();
    int inside = 0;
    for (int n = 0; n < 3000; ++n) {
      const Vec3f p{u(rng), u(rng), u(rng)};
      int32_t finest = -1;  // the reference: every patch tried
      for (size_t i = 0; i < step.patches.size(); ++i)
        if (step.patches[i].bounds.contains(p) &&
            (finest < 0 || step.patches[i].level > step.patches[size_t(finest)].level))
          finest = int32_t(i);
      const int32_t got = amr_patch_at(step, p);
      INFO("p = " << p.x << " " << p.y << " " << p.z << ", tree " << with_tree);
      CHECK(got == finest);
      inside += finest >= 0;
    }
    CHECK(inside > 1000);
  }
}

TEST_CASE("ray_hits_box agrees with a slab test in double, flat boxes and axis rays included",
          "[kernels][bvh]") {
  std::mt19937 rng(13);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  int hits = 0;
  for (int n = 0; n < 5000; ++n) {
    Box3f box;
    box.extend(Vec3f{u(rng), u(rng), u(rng)});
    Vec3f corner{u(rng), u(rng), u(rng)};
    if (n % 5 == 0) corner.z = box.lo.z;  // flat
    box.extend(corner);
    Ray ray{{u(rng), u(rng), u(rng)}, normalize(Vec3f{u(rng), u(rng), u(rng)})};
    if (n % 7 == 0) ray.dir = {0, 0, 1};       // along an axis
    if (n % 11 == 0) ray.origin.z = box.lo.z;  // on a slab
    double t0 = 0.0, t1 = 1e30;
    bool want = true;
    for (int a = 0; a < 3 && want; ++a) {
      const double o = ray.origin[a], d = ray.dir[a];
      if (d == 0.0) {
        want = o >= box.lo[a] && o <= box.hi[a];
        continue;
      }
      double ta = (box.lo[a] - o) / d, tb = (box.hi[a] - o) / d;
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      want = t0 <= t1;
    }
    // Rays that graze an edge within rounding may go either way.
    const bool got = ray_hits_box(box, ray.origin, safe_inverse(ray.dir), 0.0f, 1e30f);
    if (want && t1 - t0 < 1e-5) continue;
    INFO("n = " << n);
    CHECK(got == want);
    hits += want;
  }
  CHECK(hits > 300);
}

TEST_CASE("nearest_front_boundary and locate_tet_exact agree with a search of every item",
          "[kernels][bvh]") {
  const StepArrays arrays = hybrid_fixture();
  RenderParams params;
  params.step = arrays.view();
  const Bvh boundary = build_boundary_bvh(params.step);
  const Bvh tets = build_tet_bvh(params.step);
  params.boundary_bvh = make_span(boundary.nodes);
  params.boundary_items = make_span(boundary.items);
  params.tet_bvh = make_span(tets.nodes);
  params.tet_items = make_span(tets.items);
  const StepView& step = params.step;
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  int found = 0;
  for (int r = 0; r < 300; ++r) {
    const Ray ray = random_ray(rng, Box3f{{0, 0, 0}, {3.5f, 3, 3}});
    const float t_after = u(rng) * 2.0f;
    // The reference, by brute force: the nearest front-facing triangle after t_after, with the
    // ray through its inside (strict) or within a tolerance of it (loose); the kernel's hit
    // lies between the two.
    float strict = INFINITY, loose = INFINITY;
    for (size_t tri = 0; tri < step.boundary.size(); ++tri) {
      const BoundaryTriangle& bt = step.boundary[tri];
      const Vec3f p0 = step.vertices[bt.v[0]];
      const Vec3f e1 = step.vertices[bt.v[1]] - p0, e2 = step.vertices[bt.v[2]] - p0;
      const Vec3f n = cross(e1, e2);
      if (!(dot(n, ray.dir) < 0.0f)) continue;  // faces the ray
      const float t = dot(n, p0 - ray.origin) / dot(n, ray.dir);
      if (!(t > t_after)) continue;
      const Vec3f q = ray.origin + ray.dir * t - p0;
      const float d00 = dot(e1, e1), d01 = dot(e1, e2), d11 = dot(e2, e2);
      const float d20 = dot(q, e1), d21 = dot(q, e2), den = d00 * d11 - d01 * d01;
      const float bv = (d11 * d20 - d01 * d21) / den, bw = (d00 * d21 - d01 * d20) / den;
      const float bu = 1.0f - bv - bw;
      if (bu > -1e-3f && bv > -1e-3f && bw > -1e-3f) loose = std::min(loose, t);
      if (bu > 1e-3f && bv > 1e-3f && bw > 1e-3f) strict = std::min(strict, t);
    }
    const BoundaryHit hit = nearest_front_boundary(params, ray, t_after, -1, INFINITY);
    if (std::isfinite(strict)) {
      ++found;
      REQUIRE(hit.triangle >= 0);
      CHECK(hit.t <= strict + 1e-4f);
    }
    if (hit.triangle >= 0) {
      CHECK(hit.t > t_after);
      CHECK(hit.t >= loose - 1e-4f);
    }
  }
  CHECK(found > 20);

  for (int n = 0; n < 1000; ++n) {
    const Vec3f p{-0.5f + 4.5f * u(rng), -0.5f + 3.5f * u(rng), -0.5f + 3.5f * u(rng)};
    for (int32_t block : {-1, 0, 1}) {
      bool inside = false;  // by brute force over every tetrahedron of the block
      for (size_t t = 0; t < step.tets.size() && !inside; ++t) {
        if (block >= 0 && step.tet_block[t] != block) continue;
        float w[4];
        tet_barycentric(step, int32_t(t), p, w);
        inside = w[0] >= 1e-4f && w[1] >= 1e-4f && w[2] >= 1e-4f && w[3] >= 1e-4f;
      }
      const int32_t tet = locate_tet_exact(params, p, block);
      if (inside) {
        REQUIRE(tet >= 0);
        if (block >= 0) CHECK(step.tet_block[size_t(tet)] == block);
      }
      if (tet >= 0) {
        float w[4];
        tet_barycentric(step, tet, p, w);
        for (float wi : w) CHECK(wi >= -kPointInTetTolerance);
      }
    }
  }
}

TEST_CASE("march_amr integrates a constant field to 1 - exp(-tau L) across leaves and levels",
          "[kernels][ray_amr]") {
  StepArrays arrays;
  const auto constant = [](const Vec3f&) { return 0.5f; };
  add_patch(arrays, Box3f{{-2, -2, -2}, {2, 2, 2}}, 0, 0.5f, constant);
  add_patch(arrays, Box3f{{-1, -1, -1}, {1, 1, 1}}, 1, 0.25f, constant);
  arrays.vertices = {{-0.1f, -0.1f, -0.1f}, {0.1f, 0.1f, 0.1f}};  // a near-body box for stage 2
  build_kd(arrays, 8);
  const std::vector<Vec4f> table = {{0.2f, 0.4f, 0.8f, 0.3f}, {0.2f, 0.4f, 0.8f, 0.3f}};
  RenderParams params;
  params.step = arrays.view();
  params.tf.entries = make_span(table);
  params.tf.tf_min = 0.0f;
  params.tf.scale = 1.0f;
  params.max_level = 1;
  std::mt19937 rng(19);
  int crossing = 0;
  for (int r = 0; r < 200; ++r) {
    const Ray ray = random_ray(rng, Box3f{{-2, -2, -2}, {2, 2, 2}});
    float t0 = 0.0f, t1 = INFINITY;
    if (!clip_ray_to_box(ray, params.step.domain, t0, t1) || !(t1 - t0 > 1e-2f)) continue;
    ++crossing;
    for (int pre : {1, 0}) {
      params.preintegration = pre;
      RayAccum acc;
      PixelStats stats;
      march_amr<AmrStorage::linear>(params, ray, 0.0f, INFINITY, acc, stats);
      const float alpha = 1.0f - std::exp(-0.3f * (t1 - t0));
      CHECK(1.0f - acc.transmittance == Approx(alpha).margin(2e-5));
      CHECK(acc.color.z == Approx(0.8f * alpha).margin(2e-5));
      CHECK(stats.bound_hits == 0);
      CHECK(stats.steps > 0);
    }
    // Over a part of the ray only that part counts.
    RayAccum half;
    PixelStats stats;
    const float tm = 0.5f * (t0 + t1);
    march_amr<AmrStorage::linear>(params, ray, tm, INFINITY, half, stats);
    CHECK(1.0f - half.transmittance == Approx(1.0f - std::exp(-0.3f * (t1 - tm))).margin(2e-5));
  }
  CHECK(crossing > 50);
}
