// Segment integration (kernels/integrate.h) against closed forms and a fine numerical integral.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "kernels/integrate.h"
#include "render/preintegration.h"

using namespace hv;

namespace {

struct Table {
  std::vector<Vec4f> entries;
  RenderParams params;
  Table(std::vector<Vec4f> e, float lo, float hi) : entries(std::move(e)) {
    params.tf.entries = Span<const Vec4f>(entries.data(), entries.size());
    params.tf.tf_min = lo;
    params.tf.scale = float(entries.size() - 1) / (hi - lo);
    params.preintegration = 1;
  }
};

// Emission-absorption along a segment by the midpoint rule in double, with the transfer
// function interpolated directly (independent of the kernel's piece cutting).
Vec4f numeric(const std::vector<Vec4f>& tf, double lo, double hi, double s0, double s1, double len,
              double d0 = 1, double d1 = 1, double sp0 = 0, double sp1 = 0) {
  const int n = 200000;
  double r = 0, g = 0, b = 0, depth = 0;
  for (int i = 0; i < n; ++i) {
    const double u = (i + 0.5) / n;
    const double s = s0 + (s1 - s0) * u;
    double x = (s - lo) / (hi - lo) * double(tf.size() - 1);
    x = std::clamp(x, 0.0, double(tf.size() - 1));
    const size_t k = std::min(size_t(x), tf.size() - 2);
    const double w = x - double(k);
    auto lerp = [&](float Vec4f::*m) { return tf[k].*m * (1 - w) + tf[k + 1].*m * w; };
    const double tau = lerp(&Vec4f::w), dl = d0 + (d1 - d0) * u, sp = sp0 + (sp1 - sp0) * u;
    const double dx = len / n;
    const double trans = std::exp(-depth - 0.5 * tau * dx);
    r += (lerp(&Vec4f::x) * dl + sp) * tau * trans * dx;
    g += (lerp(&Vec4f::y) * dl + sp) * tau * trans * dx;
    b += (lerp(&Vec4f::z) * dl + sp) * tau * trans * dx;
    depth += tau * dx;
  }
  return {float(r), float(g), float(b), float(1 - std::exp(-depth))};
}

void check(const RayAccum& acc, const Vec4f& want, double margin) {
  CHECK(acc.color.x == Approx(want.x).margin(margin));
  CHECK(acc.color.y == Approx(want.y).margin(margin));
  CHECK(acc.color.z == Approx(want.z).margin(margin));
  CHECK(1.0f - acc.transmittance == Approx(want.w).margin(margin));
}

}  // namespace

TEST_CASE("tf_lookup interpolates linearly and clamps", "[kernels][integrate]") {
  Table t({{0, 0, 0, 0}, {1, 2, 3, 4}, {3, 2, 1, 0}}, 0.0f, 2.0f);
  CHECK(tf_lookup(t.params.tf, 0.5f).x == Approx(0.5f));
  CHECK(tf_lookup(t.params.tf, 1.5f).w == Approx(2.0f));
  CHECK(tf_lookup(t.params.tf, -7.0f).y == 0.0f);
  CHECK(tf_lookup(t.params.tf, 9.0f).x == 3.0f);
}

TEST_CASE("constant scalar: opacity 1-exp(-tau L), colour rgb times opacity",
          "[kernels][integrate]") {
  Table t({{0.2f, 0.4f, 0.8f, 1.5f}, {0.2f, 0.4f, 0.8f, 1.5f}}, 0.0f, 1.0f);
  for (float len : {0.001f, 0.3f, 2.0f, 50.0f}) {
    RayAccum acc;
    REQUIRE(integrate_segment(t.params, 0.5f, 0.5f, {}, {}, 0.0f, len, acc));
    const float alpha = 1.0f - std::exp(-1.5f * len);
    check(acc, {0.2f * alpha, 0.4f * alpha, 0.8f * alpha, alpha}, 2e-5);
  }
}

TEST_CASE("linear scalar, linear extinction: closed-form opacity for any length",
          "[kernels][integrate]") {
  // tau(s) = 2 s on [0, 1]; along the segment s goes 0.1 -> 0.9, so int tau = L (0.2 + 1.8) / 2.
  Table t({{1, 1, 1, 0}, {1, 1, 1, 2}}, 0.0f, 1.0f);
  for (float len : {0.01f, 0.5f, 3.0f, 40.0f}) {
    RayAccum acc;
    integrate_segment(t.params, 0.1f, 0.9f, {}, {}, 0.0f, len, acc);
    const float alpha = 1.0f - std::exp(-len * 1.0f);
    check(acc, {alpha, alpha, alpha, alpha}, 2e-5);
  }
}

TEST_CASE("varying colour across many table entries matches the numerical integral",
          "[kernels][integrate]") {
  std::vector<Vec4f> tf;
  for (int i = 0; i < 17; ++i) {
    const float x = float(i) / 16.0f;
    tf.push_back({x, 1.0f - x, 0.5f + 0.5f * std::sin(9.0f * x), 3.0f * x * x + 0.1f});
  }
  Table t(tf, -1.0f, 3.0f);
  struct Case {
    float s0, s1, len;
  };
  for (const Case c : {Case{-2.0f, 4.0f, 1.0f}, Case{2.5f, -0.5f, 0.2f}, Case{0.3f, 0.31f, 5.0f},
                       Case{1.0f, 2.0f, 20.0f}}) {
    RayAccum acc;
    integrate_segment(t.params, c.s0, c.s1, {}, {}, 0.0f, c.len, acc);
    check(acc, numeric(tf, -1.0, 3.0, c.s0, c.s1, c.len), 1e-4);
  }
}

TEST_CASE("shading terms interpolate linearly along the segment (Lum et al.)",
          "[kernels][integrate]") {
  std::vector<Vec4f> tf{{0.9f, 0.5f, 0.1f, 0.5f}, {0.1f, 0.5f, 0.9f, 2.0f}};
  Table t(tf, 0.0f, 1.0f);
  RayAccum acc;
  integrate_segment(t.params, 0.0f, 1.0f, ShadeTerms{0.3f, 0.0f}, ShadeTerms{1.0f, 0.4f}, 0.0f,
                    1.5f, acc);
  check(acc, numeric(tf, 0.0, 1.0, 0.0, 1.0, 1.5, 0.3, 1.0, 0.0, 0.4), 1e-4);
}

TEST_CASE("compositing two segments equals one segment twice as long", "[kernels][integrate]") {
  Table t({{1, 0, 0, 0.2f}, {0, 0, 1, 3.0f}}, 0.0f, 1.0f);
  RayAccum whole, parts;
  integrate_segment(t.params, 0.0f, 1.0f, {}, {}, 0.0f, 2.0f, whole);
  integrate_segment(t.params, 0.0f, 0.5f, {}, {}, 0.0f, 1.0f, parts);
  integrate_segment(t.params, 0.5f, 1.0f, {}, {}, 1.0f, 1.0f, parts);
  check(parts, {whole.color.x, whole.color.y, whole.color.z, 1.0f - whole.transmittance}, 2e-5);
  // The depth where the opacity reached one half lies inside the segment.
  REQUIRE(whole.depth_t > 0.0f);
  CHECK(whole.depth_t < 2.0f);
  CHECK(parts.depth_t == Approx(whole.depth_t).margin(0.02));
}

TEST_CASE("point sampling differs from exact integration on long segments only",
          "[kernels][integrate]") {
  const std::vector<Vec4f> tf{{1, 0, 0, 0.0f}, {0, 0, 1, 4.0f}};
  Table t(tf, 0.0f, 1.0f);
  RayAccum exact, point;
  integrate_segment(t.params, 0.0f, 1.0f, {}, {}, 0.0f, 3.0f, exact);
  t.params.preintegration = 0;
  integrate_segment(t.params, 0.0f, 1.0f, {}, {}, 0.0f, 3.0f, point);
  // Same optical depth (linear tau: the midpoint is exact), so the same opacity...
  CHECK(point.transmittance == Approx(exact.transmittance).margin(1e-5));
  // ...but the point sample takes the midpoint colour for the whole segment: it must differ.
  CHECK(std::fabs(point.color.x - exact.color.x) > 0.01f);
  CHECK(exact.color.x == Approx(numeric(tf, 0, 1, 0, 1, 3).x).margin(1e-4));
}

TEST_CASE("NaN and infinite values add nothing and are reported", "[kernels][integrate]") {
  Table t({{1, 1, 1, 1}, {1, 1, 1, 1}}, 0.0f, 1.0f);
  RayAccum acc;
  CHECK_FALSE(integrate_segment(t.params, NAN, 0.5f, {}, {}, 0.0f, 1.0f, acc));
  CHECK_FALSE(integrate_segment(t.params, 0.5f, INFINITY, {}, {}, 0.0f, 1.0f, acc));
  CHECK(acc.transmittance == 1.0f);
  CHECK(acc.color.x == 0.0f);
}

TEST_CASE("shade_terms: two-sided Blinn-Phong, flat where the gradient vanishes",
          "[kernels][integrate]") {
  ShadeParams shade;
  shade.enabled = 1;
  shade.light_dir = {0, 0, 1};
  shade.ambient = 0.2f;
  shade.diffuse = 0.6f;
  shade.specular = 0.5f;
  shade.shininess = 8.0f;
  const Vec3f view{0, 0, -1};  // looking down -z at a light behind the viewer
  const ShadeTerms facing = shade_terms(shade, {0, 0, 3}, view);
  const ShadeTerms back = shade_terms(shade, {0, 0, -3}, view);
  CHECK(facing.diffuse == Approx(0.8f));
  CHECK(facing.specular == Approx(0.5f));
  CHECK(back.diffuse == Approx(facing.diffuse));
  const ShadeTerms side = shade_terms(shade, {1, 0, 0}, view);
  CHECK(side.diffuse == Approx(0.2f));
  CHECK(side.specular == Approx(0.0f).margin(1e-6));
  const ShadeTerms flat = shade_terms(shade, {0, 0, 0}, view);
  CHECK(flat.diffuse == Approx(0.8f));
  CHECK(flat.specular == 0.0f);
}

TEST_CASE("clear ranges: zero extinction at the table's ends, and such segments add nothing",
          "[kernels][integrate]") {
  // Table coordinates equal the values here (7 entries over [0, 6]).
  const std::vector<Vec4f> entries{{1, 0, 0, 0},    {0, 1, 0, 0}, {0, 0, 1, 0.5f}, {1, 1, 0, 0},
                                   {0, 1, 1, 1.0f}, {1, 0, 1, 0}, {1, 1, 1, 0}};
  const TfView tf = make_tf_view(entries, 0.0f, 6.0f);
  CHECK(tf.clear_below == 1.0f);  // entries 0 and 1; the zero at 3 is inside, not claimed
  CHECK(tf.clear_above == 5.0f);
  CHECK(segment_clear(tf, 0.0f, 1.0f));
  CHECK(segment_clear(tf, -5.0f, 0.5f));  // below the range the first entry holds
  CHECK(segment_clear(tf, 5.0f, 9.0f));
  CHECK_FALSE(segment_clear(tf, 0.5f, 1.5f));
  CHECK_FALSE(segment_clear(tf, 4.9f, 5.0f));
  CHECK_FALSE(segment_clear(tf, 3.0f, 3.0f));
  CHECK_FALSE(segment_clear(tf, 0.5f, 5.5f));  // both ends clear, the values between are not
  CHECK_FALSE(segment_clear(tf, NAN, 0.0f));
  CHECK_FALSE(segment_clear(TfView{}, 0.0f, 0.0f));  // a hand-made view claims nothing

  // What segment_clear lets the march skip adds nothing by either integrator, whatever the
  // shading terms and the length.
  RenderParams params;
  params.tf = tf;
  for (const int pre : {0, 1}) {
    params.preintegration = pre;
    for (const auto& [s0, s1] :
         {std::pair{0.0f, 1.0f}, {-3.0f, 0.7f}, {5.0f, 5.0f}, {5.5f, 8.0f}}) {
      REQUIRE(segment_clear(tf, s0, s1));
      RayAccum acc;
      acc.transmittance = 0.7f;
      acc.color = {0.1f, 0.2f, 0.3f};
      REQUIRE(integrate_segment(params, s0, s1, {0.9f, 0.4f}, {0.1f, 3.0f}, 2.0f, 50.0f, acc));
      CHECK(acc.transmittance == 0.7f);
      CHECK(acc.color.x == 0.1f);
      CHECK(acc.color.y == 0.2f);
      CHECK(acc.color.z == 0.3f);
      CHECK(acc.depth_t < 0.0f);
    }
  }

  // A table without extinction anywhere is clear everywhere.
  const std::vector<Vec4f> dark{{1, 1, 1, 0}, {1, 1, 1, 0}};
  const TfView none = make_tf_view(dark, -1.0f, 1.0f);
  CHECK(segment_clear(none, -100.0f, 100.0f));
}

namespace {

// A lit constant-step table (render_params.h StepTables) of `size` nodes over [lo, hi] for
// segments of length `len` through t's transfer function, and the parameters that read it.
struct StepTable {
  std::vector<Vec4f> planes;
  RenderParams params;
  StepTable(const Table& t, float lo, float hi, int size, float len) : params(t.params) {
    planes.resize(2 * size_t(size) * size_t(size));
    build_step_table(t.params.tf, lo, hi, size, len, true, planes.data());
    params.step_tables.planes = Span<const Vec4f>(planes.data(), planes.size());
    params.step_tables.size = size;
    params.step_tables.planes_per_table = 2;
    params.step_tables.lo = lo;
    params.step_tables.scale = float(size - 1) / (hi - lo);
  }
};

// What integrate_step_table blends, picked out by the shading: emission E and opacity (plain),
// the u-moment of emission E1 (diffuse 0 -> 1), the u-moment of opacity A1 (specular 0 -> 1).
struct Moments {
  Vec3f e, e1;
  float opacity = 0, a1 = 0;
};

Moments moments(const RenderParams& params, float s0, float s1, float len, bool table) {
  const ShadeTerms plain{1, 0}, zero{0, 0}, diffuse{1, 0}, specular{0, 1};
  RayAccum a, b, c;
  auto run = [&](ShadeTerms sh0, ShadeTerms sh1, RayAccum& acc) {
    if (table) {
      REQUIRE(integrate_step_table(params, 0, s0, s1, sh0, sh1, 0.0f, len, acc));
    } else {
      REQUIRE(integrate_segment(params, s0, s1, sh0, sh1, 0.0f, len, acc));
    }
  };
  run(plain, plain, a);
  run(zero, diffuse, b);
  run(zero, specular, c);
  return {a.color, b.color, 1.0f - a.transmittance, c.color.x};
}

// The colourful function of the test above: 17 entries over [-1, 3].
std::vector<Vec4f> varied_tf() {
  std::vector<Vec4f> tf;
  for (int i = 0; i < 17; ++i) {
    const float x = float(i) / 16.0f;
    tf.push_back({x, 1.0f - x, 0.5f + 0.5f * std::sin(9.0f * x), 3.0f * x * x + 0.1f});
  }
  return tf;
}

}  // namespace

TEST_CASE("constant-step table: every node is the exact integral of its segment",
          "[kernels][integrate][step_table]") {
  // Nodes every 5/32 over [-1.5, 3.5], entries every 1/4 over [-1, 3]: nodes fall between
  // entries and beyond the function's range (where it is clamped).
  const std::vector<Vec4f> tf = varied_tf();
  const Table t(tf, -1.0f, 3.0f);
  const float lo = -1.5f, hi = 3.5f, len = 0.7f;
  const int size = 33;
  const StepTable st(t, lo, hi, size, len);
  for (const auto& [i, j] : {std::pair{0, 0},
                             {0, 32},
                             {32, 0},
                             {5, 6},
                             {6, 5},
                             {16, 16},
                             {3, 29},
                             {30, 2},
                             {11, 12},
                             {20, 17},
                             {32, 32}}) {
    const float s0 = lo + float(i) * (hi - lo) / float(size - 1);
    const float s1 = lo + float(j) * (hi - lo) / float(size - 1);
    INFO("node (" << i << ", " << j << "): " << s0 << " -> " << s1);
    const Moments got = moments(st.params, s0, s1, len, true);
    const Moments want = moments(t.params, s0, s1, len, false);
    for (int c = 0; c < 3; ++c) {
      CHECK(got.e[c] == Approx(want.e[c]).margin(2e-5));
      CHECK(got.e1[c] == Approx(want.e1[c]).margin(2e-5));
    }
    CHECK(got.opacity == Approx(want.opacity).margin(2e-5));
    CHECK(got.a1 == Approx(want.a1).margin(2e-5));
  }
}

TEST_CASE("constant-step table: between nodes within the bilinear bound",
          "[kernels][integrate][step_table]") {
  // Bound. The lookup is sum_c w_c f(c) over the cell's corners c, so its error at x is at most
  // sum_c w_c |f(x) - f(c)| <= sum_c w_c (K0 |x0 - c0| + K1 |x1 - c1|) <= h (K0 + K1) / 2, h the
  // node spacing (sum_c w_c |x0 - c0| = 2 h f0 (1 - f0) <= h / 2), K0, K1 the Lipschitz constants
  // of f in the front and back values. Moving the back value by d moves s(u) by u d and the
  // optical depth to u by at most L Lt d u^2 / 2 (Lt: the extinction's Lipschitz constant in s),
  // so the opacity 1 - T(1) moves by at most L Lt d / 2, and emission (colour c, tau c of
  // Lipschitz constant Lg and bound G) by at most L d (Lg / 2 + G L Lt / 6); the front value
  // likewise with 1 - u: L Lt d / 2 and L d (Lg / 2 + G L Lt / 3). Hence
  //   opacity: h L Lt / 2,   emission: h L (Lg + G L Lt / 2) / 2,
  // and the same for the u-moments (their weight u is at most 1), A1 taking c = 1. Plus the
  // nodes' own float error (2e-5 above).
  const std::vector<Vec4f> tf = varied_tf();
  const Table t(tf, -1.0f, 3.0f);
  const float lo = -1.5f, hi = 3.5f, len = 0.7f;
  const int size = 129;
  const StepTable st(t, lo, hi, size, len);
  const double per_s = t.params.tf.scale;  // entries per scalar unit
  double lt = 0, tau_max = 0, lg[3] = {0, 0, 0}, g[3] = {0, 0, 0};
  for (size_t i = 0; i + 1 < tf.size(); ++i) {
    const Vec4f a = tf[i], b = tf[i + 1];
    lt = std::max(lt, std::fabs(double(b.w) - a.w) * per_s);
    tau_max = std::max({tau_max, double(a.w), double(b.w)});
    const float ca[3] = {a.x, a.y, a.z}, cb[3] = {b.x, b.y, b.z};
    for (int c = 0; c < 3; ++c) {
      const double c_max = std::max(std::fabs(ca[c]), std::fabs(cb[c]));
      lg[c] = std::max(lg[c], (std::fabs(double(b.w) - a.w) * c_max +
                               std::max(a.w, b.w) * std::fabs(double(cb[c]) - ca[c])) *
                                  per_s);
      g[c] = std::max({g[c], std::fabs(double(a.w) * ca[c]), std::fabs(double(b.w) * cb[c])});
    }
  }
  const double h = double(hi - lo) / (size - 1), nodes = 2e-5;
  const double bound_opacity = h * len * lt / 2 + nodes;
  const double bound_a1 = h * len * (lt + tau_max * len * lt / 2) / 2 + nodes;
  double worst = 0;  // the largest error over its bound
  uint32_t seed = 12345;
  auto uniform = [&] {
    seed = seed * 1664525u + 1013904223u;
    return lo + (hi - lo) * float(seed >> 8) / float(1 << 24);
  };
  for (int n = 0; n < 3000; ++n) {
    const float s0 = uniform();
    // Half the pairs close together, as the march's neighbouring samples mostly are.
    const float s1 = n % 2 ? uniform() : std::clamp(s0 + 0.05f * (uniform() - 1.0f), lo, hi);
    INFO(s0 << " -> " << s1);
    const Moments got = moments(st.params, s0, s1, len, true);
    const Moments want = moments(t.params, s0, s1, len, false);
    for (int c = 0; c < 3; ++c) {
      const double bound_e = h * len * (lg[c] + g[c] * len * lt / 2) / 2 + nodes;
      CHECK(std::fabs(got.e[c] - want.e[c]) <= bound_e);
      CHECK(std::fabs(got.e1[c] - want.e1[c]) <= bound_e);
      worst = std::max(worst, std::fabs(got.e[c] - want.e[c]) / bound_e);
    }
    CHECK(std::fabs(got.opacity - want.opacity) <= bound_opacity);
    CHECK(std::fabs(got.a1 - want.a1) <= bound_a1);
    worst = std::max(worst, std::fabs(got.opacity - want.opacity) / bound_opacity);
  }
  // The bound is not vacuous: the table is not exact between nodes.
  CHECK(worst > 0.01);
}

TEST_CASE("constant-step table: values outside it are left to the exact integrator",
          "[kernels][integrate][step_table]") {
  const Table t(varied_tf(), -1.0f, 3.0f);
  const StepTable st(t, -1.0f, 3.0f, 17, 0.5f);
  for (const auto& [s0, s1] :
       {std::pair{-1.01f, 0.0f}, {0.0f, 3.01f}, {NAN, 1.0f}, {1.0f, INFINITY}}) {
    RayAccum acc;
    CHECK_FALSE(integrate_step_table(st.params, 0, s0, s1, {}, {}, 0.0f, 0.5f, acc));
    CHECK(acc.transmittance == 1.0f);
    CHECK(acc.color.x == 0.0f);
  }
  // A table without its lit plane cannot shade a segment whose shading varies.
  RenderParams unlit = st.params;
  unlit.step_tables.planes_per_table = 1;
  RayAccum acc;
  CHECK(integrate_step_table(unlit, 0, 0.5f, 1.0f, {}, {}, 0.0f, 0.5f, acc));
  CHECK(acc.transmittance < 1.0f);
  RayAccum lit;
  CHECK_FALSE(integrate_step_table(unlit, 0, 0.5f, 1.0f, {0.3f, 0}, {1, 0.2f}, 0.0f, 0.5f, lit));
}

TEST_CASE("exp_neg_small: within one float ulp of exp over the sub-pieces' depths",
          "[kernels][integrate]") {
  for (int i = 0; i <= 1000; ++i) {
    const float x = kMaxPieceDepth * 1.01f * float(i) / 1000.0f;
    const double want = std::exp(-double(x));
    CHECK(std::fabs(double(exp_neg_small(x)) - want) <= 1.2e-7 * want);
  }
}

TEST_CASE("transfer-function breaks: straight runs merge, bends stay", "[kernels][integrate]") {
  // Two straight runs (a ramp up to entry 6, down to 10) and a curve after it.
  std::vector<Vec4f> tf;
  for (int i = 0; i <= 10; ++i) {
    const float x = i <= 6 ? float(i) : 12.0f - float(i);
    tf.push_back({0.125f * x, 0.5f, 1.0f - 0.0625f * x, 2.0f * x});
  }
  for (int i = 11; i <= 16; ++i) tf.push_back({0.0f, 0.5f, 1.0f, float((i - 10) * (i - 10))});
  const TfBreaks exact = find_tf_breaks(tf, 0.0f);
  CHECK(exact.breaks == std::vector<int32_t>{0, 6, 10, 11, 12, 13, 14, 15, 16});
  REQUIRE(exact.below.size() == tf.size());
  CHECK(exact.below[0] == 0);
  CHECK(exact.below[5] == 0);
  CHECK(exact.below[6] == 1);
  CHECK(exact.below[9] == 1);
  CHECK(exact.below[16] == 8);
  // A tolerance as large as the curve's bend merges it too.
  CHECK(find_tf_breaks(tf, 0.1f).breaks.size() < exact.breaks.size());
  // A zigzag: every entry is a break.
  std::vector<Vec4f> zigzag;
  for (int i = 0; i < 64; ++i) zigzag.push_back({0.5f, 0.5f, 0.5f, float((i % 2) * (i + 1))});
  CHECK(find_tf_breaks(zigzag, 1e-5f).breaks.size() == zigzag.size());
}

TEST_CASE("segments cut at breaks only integrate as those cut at every entry",
          "[kernels][integrate]") {
  // A resampled user function: colours and opacity piecewise linear over a few points, then
  // taken to the display and extinction spaces as sample_transfer_function does (curved), on
  // 1024 entries.
  std::vector<Vec4f> tf;
  for (int i = 0; i < 1024; ++i) {
    const float u = float(i) / 1023.0f;
    const float r = u < 0.5f ? 0.2f + 1.2f * u : 0.8f - 0.6f * (u - 0.5f);
    const float opacity = u < 0.3f ? 0.0f : u < 0.35f ? 8.0f * (u - 0.3f) : 0.4f + 0.3f * u;
    tf.push_back({r * r, 0.3f, (1.0f - u) * (1.0f - u), -std::log1p(-opacity) / 0.05f});
  }
  Table every(tf, 0.0f, 4.0f);
  const TfBreaks exact = find_tf_breaks(tf, 0.0f);
  const TfBreaks loose = find_tf_breaks(tf, kDefaultTfTolerance);
  CHECK(loose.breaks.size() < tf.size() / 2);
  for (const TfBreaks* b : {&exact, &loose}) {
    Table cut(tf, 0.0f, 4.0f);
    cut.params.tf =
        make_tf_view(cut.entries, 0.0f, 4.0f, make_span(b->breaks), make_span(b->below));
    REQUIRE(cut.params.tf.breaks.size() == b->breaks.size());
    uint32_t seed = 7;
    auto next = [&seed] {
      seed = seed * 1664525u + 1013904223u;
      return float(seed >> 8) / float(1u << 24);
    };
    for (int n = 0; n < 500; ++n) {
      const float s0 = -0.5f + 5.0f * next(), s1 = -0.5f + 5.0f * next();
      const float len = 0.001f + 0.2f * next();
      const ShadeTerms sh0{0.3f + 0.7f * next(), 0.2f * next()}, sh1{0.3f + 0.7f * next(), 0.0f};
      RayAccum a, b2;
      integrate_segment(every.params, s0, s1, sh0, sh1, 0.0f, len, a);
      integrate_segment(cut.params, s0, s1, sh0, sh1, 0.0f, len, b2);
      INFO("segment " << s0 << " -> " << s1 << ", length " << len);
      // Exactly collinear runs: rounding only; the default tolerance: its share of the channel.
      const double margin = b == &exact ? 2e-6 : 3e-5;
      CHECK(b2.color.x == Approx(a.color.x).margin(margin));
      CHECK(b2.color.y == Approx(a.color.y).margin(margin));
      CHECK(b2.color.z == Approx(a.color.z).margin(margin));
      CHECK(b2.transmittance == Approx(a.transmittance).margin(margin));
    }
  }
}
