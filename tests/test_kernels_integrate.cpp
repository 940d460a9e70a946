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
