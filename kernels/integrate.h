// Ray integration: transfer-function lookup, Blinn-Phong shading terms, and the integral of
// one ray segment along which the scalar is linear (inside a tetrahedron exactly; between two
// AMR samples by assumption).
//
// The model is emission-absorption: over a segment of length L with scalar s(u) = s0 + u (s1 -
// s0), u in [0, 1], extinction tau(s) and colour c(s) from the piecewise-linear transfer
// function, the segment adds
//   C = int_0^1 L tau(s(u)) [c(s(u)) D(u) + S(u)] exp(-L int_0^u tau(s(v)) dv) du
// where D (ambient + diffuse) and S (specular) are the shading terms, interpolated linearly
// between the segment's ends as Lum, Wilson and Ma (2004) do for pre-integrated lighting.
//
// Exact integration (params.preintegration): the segment is cut where s crosses a table entry,
// so that tau and c are linear on every piece; the transmittance of a piece is then closed
// form (its optical depth is a quadratic in the distance) and the emission is integrated by
// 3-point Gauss-Legendre on sub-pieces of optical depth at most kMaxPieceDepth (relative error
// below 1e-5), whatever the segment's length. Point sampling (!preintegration, and the
// reference integrator) takes the value at one point and holds it over the length.
#pragma once

#include <cmath>
#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/render_params.h"

namespace hv {

constexpr float kMaxPieceDepth = 0.25f;
constexpr int kMaxSubPieces = 4096;
// Inside a segment, integration stops only once what is left cannot show (the ray loops stop
// earlier, at kOpaqueTransmittance, between segments).
constexpr float kNegligibleTransmittance = 1e-6f;

// Colour and extinction at scalar s (clamped to the table's range). s must be finite.
HV_HOST_DEVICE inline Vec4f tf_lookup(const TfView& tf, float s) {
  const int last = static_cast<int>(tf.entries.size()) - 1;
  float x = (s - tf.tf_min) * tf.scale;
  if (!(x > 0.0f)) return tf.entries[0];
  if (x >= static_cast<float>(last)) return tf.entries[last];
  const int i = static_cast<int>(x);
  const float w = x - static_cast<float>(i);
  const Vec4f a = tf.entries[i];
  const Vec4f b = tf.entries[i + 1 <= last ? i + 1 : last];
  return a * (1.0f - w) + b * w;
}

// True when every value between s0 and s1 lies in a clear range of the table (TfView's
// clear_below / clear_above): the segment then adds nothing, whatever its shading and length,
// by either integrator. False for non-finite values (integrate_segment reports them).
HV_HOST_DEVICE inline bool segment_clear(const TfView& tf, float s0, float s1) {
  const float x0 = (s0 - tf.tf_min) * tf.scale, x1 = (s1 - tf.tf_min) * tf.scale;
  return (x0 <= tf.clear_below && x1 <= tf.clear_below) ||
         (x0 >= tf.clear_above && x1 >= tf.clear_above);
}

// Shading terms at one point: D multiplies the transfer-function colour, S is added (white).
struct ShadeTerms {
  float diffuse = 1.0f;
  float specular = 0.0f;
};

// Two-sided Blinn-Phong from the field gradient; a zero or non-finite gradient (a flat region
// has no normal) is lit as if it faced the light, without a highlight.
HV_HOST_DEVICE inline ShadeTerms shade_terms(const ShadeParams& shade, const Vec3f& gradient,
                                             const Vec3f& ray_dir) {
  ShadeTerms terms;
  if (!shade.enabled) return terms;
  const float len = length(gradient);
  if (!(len > 1e-20f) || !std::isfinite(len)) {
    terms.diffuse = shade.ambient + shade.diffuse;
    return terms;
  }
  const Vec3f n = gradient / len;
  const Vec3f half_vec = normalize(shade.light_dir - ray_dir);
  const float n_dot_l = std::fabs(dot(n, shade.light_dir));
  const float n_dot_h = std::fabs(dot(n, half_vec));
  terms.diffuse = shade.ambient + shade.diffuse * n_dot_l;
  terms.specular = shade.specular * std::pow(n_dot_h, shade.shininess);
  return terms;
}

// exp(-x) for 0 <= x <= kMaxPieceDepth (with some rounding over it): the degree-6 Taylor
// polynomial, whose error x^7 / 7! is below 1.3e-8 there (2e-8 relative, under one float ulp
// of the result). The sub-pieces of integrate_linear_piece have at most that optical depth, so
// their transmittances take six fused multiply-adds instead of a call of the exponential (12 %
// of a CPU frame of the AMR march; bench/NOTES.md, issue 17).
HV_HOST_DEVICE inline float exp_neg_small(float x) {
  constexpr float c2 = 1.0f / 2.0f, c3 = 1.0f / 6.0f, c4 = 1.0f / 24.0f, c5 = 1.0f / 120.0f;
  constexpr float c6 = 1.0f / 720.0f;
  return 1.0f - x * (1.0f - x * (c2 - x * (c3 - x * (c4 - x * (c5 - x * c6)))));
}

// Adds a piece of optical depth `depth` and premultiplied colour `color` (relative to the piece's
// start) that begins at ray distance t0 and has length len.
HV_HOST_DEVICE inline void composite_piece(RayAccum& acc, const Vec3f& color, float piece_trans,
                                           float t0, float len) {
  acc.color += color * acc.transmittance;
  const float before = acc.transmittance;
  acc.transmittance *= piece_trans;
  if (acc.depth_t < 0.0f && acc.transmittance <= 0.5f) {
    // Where inside the piece the opacity crossed one half, assuming uniform attenuation.
    const float need = 0.5f / before;  // transmittance of the piece's part before the crossing
    float frac = 1.0f;
    if (piece_trans < 1.0f && need < 1.0f) {
      frac = std::log(need) / std::log(piece_trans > 1e-30f ? piece_trans : 1e-30f);
      frac = clamp_to(frac, 0.0f, 1.0f);
    }
    acc.depth_t = t0 + frac * len;
  }
}

// One sample's value held over a length (point sampling). Non-finite s: transparent.
HV_HOST_DEVICE inline void integrate_point(const TfView& tf, float s, const ShadeTerms& terms,
                                           float t0, float len, RayAccum& acc) {
  const Vec4f e = tf_lookup(tf, s);
  const float tau = max_of(e.w, 0.0f);
  const float trans = std::exp(-tau * len);
  const float alpha = 1.0f - trans;
  const Vec3f rgb{e.x * terms.diffuse + terms.specular, e.y * terms.diffuse + terms.specular,
                  e.z * terms.diffuse + terms.specular};
  composite_piece(acc, rgb * alpha, trans, t0, len);
}

// Exact integral of one piece where tau, colour and the shading terms are all linear in the
// distance x in [0, len]: a = values at x = 0, b = at x = len.
HV_HOST_DEVICE inline void integrate_linear_piece(const Vec4f& a, const Vec4f& b, ShadeTerms sa,
                                                  ShadeTerms sb, float t0, float len,
                                                  RayAccum& acc) {
  const float tau_a = max_of(a.w, 0.0f), tau_b = max_of(b.w, 0.0f);
  const float depth = 0.5f * (tau_a + tau_b) * len;
  if (!(depth > 0.0f)) return;  // no extinction: no emission either
  int subs = static_cast<int>(std::ceil(depth / kMaxPieceDepth));
  subs = clamp_to(subs, 1, kMaxSubPieces);
  // Every sub-piece within kMaxPieceDepth (all but pieces deeper than the sub-piece bound
  // allows, which are opaque long before their end): the polynomial exponential holds.
  const bool shallow = depth <= kMaxPieceDepth * static_cast<float>(kMaxSubPieces);
  // Gauss-Legendre nodes on [0, 1] and weights.
  const float g0 = 0.5f - 0.5f * 0.7745966692414834f, g2 = 0.5f + 0.5f * 0.7745966692414834f;
  const float w_outer = 5.0f / 18.0f, w_mid = 8.0f / 18.0f;
  const float inv_subs = 1.0f / static_cast<float>(subs);
  for (int k = 0; k < subs && acc.transmittance > kNegligibleTransmittance; ++k) {
    const float u0 = static_cast<float>(k) * inv_subs;
    const float u1 = static_cast<float>(k + 1) * inv_subs;
    const float h = (u1 - u0) * len;
    // Extinction along the sub-piece: tau(x) = ta + (tb - ta) x / h for x in [0, h].
    const float ta = tau_a + (tau_b - tau_a) * u0;
    const float tb = tau_a + (tau_b - tau_a) * u1;
    Vec3f sum;
    const float nodes[3] = {g0, 0.5f, g2};
    const float weights[3] = {w_outer, w_mid, w_outer};
    for (int q = 0; q < 3; ++q) {
      const float v = nodes[q];
      const float u = u0 + (u1 - u0) * v;
      const float x = v * h;
      const float tau = ta + (tb - ta) * v;
      const float arg = ta * x + 0.5f * (tb - ta) * x * v;
      const float trans = shallow ? exp_neg_small(arg) : std::exp(-arg);
      const float d = sa.diffuse + (sb.diffuse - sa.diffuse) * u;
      const float spec = sa.specular + (sb.specular - sa.specular) * u;
      const float r = a.x + (b.x - a.x) * u, g = a.y + (b.y - a.y) * u, bl = a.z + (b.z - a.z) * u;
      const float wgt = weights[q] * h * tau * trans;
      sum += Vec3f{r * d + spec, g * d + spec, bl * d + spec} * wgt;
    }
    const float piece_depth = 0.5f * (ta + tb) * h;
    const float piece_trans = shallow ? exp_neg_small(piece_depth) : std::exp(-piece_depth);
    composite_piece(acc, sum, piece_trans, t0 + u0 * len, h);
  }
}

// The segment [t0, t0 + len] with scalar s0 -> s1 and shading terms sh0 -> sh1 at its ends.
// Returns false (and adds nothing) when a value is NaN or infinite.
HV_HOST_DEVICE inline bool integrate_segment(const RenderParams& params, float s0, float s1,
                                             ShadeTerms sh0, ShadeTerms sh1, float t0, float len,
                                             RayAccum& acc) {
  if (!std::isfinite(s0) || !std::isfinite(s1)) return false;
  if (!(len > 0.0f)) return true;
  if (!params.preintegration) {
    ShadeTerms mid{0.5f * (sh0.diffuse + sh1.diffuse), 0.5f * (sh0.specular + sh1.specular)};
    integrate_point(params.tf, 0.5f * (s0 + s1), mid, t0, len, acc);
    return true;
  }
  const TfView& tf = params.tf;
  const float last = static_cast<float>(tf.entries.size() - 1);
  // Table coordinates of the ends; pieces end where the coordinate crosses an integer in
  // [0, last] (outside that range the table is clamped, hence constant).
  const float x0 = (s0 - tf.tf_min) * tf.scale;
  const float x1 = (s1 - tf.tf_min) * tf.scale;
  const float lo = clamp_to(min_of(x0, x1), -1.0f, last + 1.0f);
  const float hi = clamp_to(max_of(x0, x1), -1.0f, last + 1.0f);
  const float dx = x1 - x0;
  float u_prev = 0.0f;
  Vec4f e_prev = tf_lookup(tf, s0);
  ShadeTerms sh_prev = sh0;
  // Table entries strictly inside (lo, hi), visited in ray order; with the table's breaks known,
  // only those among them where the function bends (the others lie on the line of their piece).
  const int first = max_of(static_cast<int>(std::floor(lo)) + 1, 0);
  const int end = min_of(static_cast<int>(std::ceil(hi)) - 1, static_cast<int>(last));
  int knot_lo = first, knots = end >= first ? end - first + 1 : 0;
  const bool by_breaks = !tf.breaks.empty() && knots > 0;
  if (by_breaks) {
    const int below_first = tf.break_below[first];
    knot_lo = tf.breaks[below_first] == first ? below_first : below_first + 1;
    knots = max_of(tf.break_below[end] - knot_lo + 1, 0);
  }
  for (int k = 0; k <= knots && acc.transmittance > kNegligibleTransmittance; ++k) {
    float u_next = 1.0f;
    Vec4f e_next;
    if (k < knots) {
      const int i = dx > 0.0f ? knot_lo + k : knot_lo + knots - 1 - k;
      const int knot = by_breaks ? tf.breaks[i] : i;
      u_next = clamp_to((static_cast<float>(knot) - x0) / dx, u_prev, 1.0f);
      e_next = tf.entries[knot];
    } else {
      e_next = tf_lookup(tf, s1);
    }
    ShadeTerms sh_next{sh0.diffuse + (sh1.diffuse - sh0.diffuse) * u_next,
                       sh0.specular + (sh1.specular - sh0.specular) * u_next};
    if (u_next > u_prev) {
      integrate_linear_piece(e_prev, e_next, sh_prev, sh_next, t0 + u_prev * len,
                             (u_next - u_prev) * len, acc);
    }
    u_prev = u_next;
    e_prev = e_next;
    sh_prev = sh_next;
  }
  return true;
}

// Bilinear blend of the four table entries around (i + f0, j + f1), q pointing at (i, j).
HV_HOST_DEVICE inline Vec4f step_table_blend(const Vec4f* q, int32_t size, float f0, float f1) {
  const Vec4f front0 = q[0] + (q[1] - q[0]) * f1;
  const Vec4f front1 = q[size] + (q[size + 1] - q[size]) * f1;
  return front0 + (front1 - front0) * f0;
}

// One regular step of the AMR march (its length the step of table `table`, render_params.h
// StepTables) with scalar s0 -> s1 and shading sh0 -> sh1, from the table by one bilinear
// lookup; t0 and len place it on the ray (depth image). Returns false and adds nothing where
// the table cannot give it (a value outside the table's range, or not finite): the caller then
// integrates the segment with integrate_segment.
HV_HOST_DEVICE inline bool integrate_step_table(const RenderParams& params, int32_t table, float s0,
                                                float s1, ShadeTerms sh0, ShadeTerms sh1, float t0,
                                                float len, RayAccum& acc) {
  const StepTables& st = params.step_tables;
  const float last = static_cast<float>(st.size - 1);
  const float x0 = (s0 - st.lo) * st.scale, x1 = (s1 - st.lo) * st.scale;
  if (!(x0 >= 0.0f && x0 <= last && x1 >= 0.0f && x1 <= last)) return false;
  // A clear segment adds nothing, as by integrate_segment (the blend of a table cell that
  // straddles a clear range's end would add a little).
  if (segment_clear(params.tf, s0, s1)) return true;
  const int32_t i0 = min_of(static_cast<int32_t>(x0), st.size - 2);
  const int32_t i1 = min_of(static_cast<int32_t>(x1), st.size - 2);
  const uint64_t plane = static_cast<uint64_t>(st.size) * static_cast<uint64_t>(st.size);
  const Vec4f* q =
      st.planes.data() +
      static_cast<uint64_t>(table) * static_cast<uint64_t>(st.planes_per_table) * plane +
      static_cast<uint64_t>(i0) * static_cast<uint64_t>(st.size) + static_cast<uint64_t>(i1);
  const float f0 = x0 - static_cast<float>(i0), f1 = x1 - static_cast<float>(i1);
  const Vec4f e = step_table_blend(q, st.size, f0, f1);
  const float opacity = clamp_to(e.w, 0.0f, 1.0f);
  Vec3f color{e.x * sh0.diffuse + opacity * sh0.specular,
              e.y * sh0.diffuse + opacity * sh0.specular,
              e.z * sh0.diffuse + opacity * sh0.specular};
  if (sh1.diffuse != sh0.diffuse || sh1.specular != sh0.specular) {
    if (st.planes_per_table < 2) return false;  // an unlit table (never for a lit frame)
    const Vec4f m = step_table_blend(q + plane, st.size, f0, f1);
    const float dd = sh1.diffuse - sh0.diffuse, ds = sh1.specular - sh0.specular;
    color += Vec3f{m.x * dd + m.w * ds, m.y * dd + m.w * ds, m.z * dd + m.w * ds};
  }
  composite_piece(acc, color, 1.0f - opacity, t0, len);
  return true;
}

}  // namespace hv
