#include "render/preintegration.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "core/parallel.h"
#include "kernels/integrate.h"

namespace hv {

TfBreaks find_tf_breaks(const std::vector<Vec4f>& entries, float tolerance) {
  TfBreaks out;
  const int32_t n = static_cast<int32_t>(entries.size());
  if (n < 2) return out;
  const auto channel = [](const Vec4f& e, int c) {
    return c == 0 ? e.x : c == 1 ? e.y : c == 2 ? e.z : e.w;
  };
  double tol[4];
  for (int c = 0; c < 4; ++c) {
    float largest = 1.0f;
    for (const Vec4f& e : entries) largest = std::max(largest, std::fabs(channel(e, c)));
    tol[c] = double(tolerance) * largest;
  }
  // Greedy runs: from each break the longest stretch whose inner entries all lie within the
  // tolerance of the line through its ends. For a run from entry i, entry k holds the line's
  // slope m (per index) to [(e_k - e_i - tol) / (k - i), (e_k - e_i + tol) / (k - i)], so the
  // inner entries so far leave an interval of slopes, and end j qualifies when (e_j - e_i) /
  // (j - i) lies in it: one pass over the table.
  out.breaks.push_back(0);
  for (int32_t i = 0; i < n - 1;) {
    double lo[4], hi[4];
    for (int c = 0; c < 4; ++c) lo[c] = -INFINITY, hi[c] = INFINITY;
    int32_t j = i + 1;
    for (; j + 1 < n; ++j) {
      // Entry j becomes an inner entry; does j + 1 still end a straight run?
      bool straight = true;
      for (int c = 0; c < 4; ++c) {
        const double base = channel(entries[size_t(i)], c);
        const double dj = double(j - i), dn = double(j + 1 - i);
        lo[c] = std::max(lo[c], (channel(entries[size_t(j)], c) - base - tol[c]) / dj);
        hi[c] = std::min(hi[c], (channel(entries[size_t(j)], c) - base + tol[c]) / dj);
        const double slope = (channel(entries[size_t(j + 1)], c) - base) / dn;
        straight = straight && slope >= lo[c] && slope <= hi[c];
      }
      if (!straight) break;
    }
    out.breaks.push_back(j);
    i = j;
  }
  out.below.resize(static_cast<size_t>(n));
  size_t b = 0;
  for (int32_t i = 0; i < n; ++i) {
    while (b + 1 < out.breaks.size() && out.breaks[b + 1] <= i) ++b;
    out.below[static_cast<size_t>(i)] = static_cast<int32_t>(b);
  }
  return out;
}

TfView make_tf_view(const std::vector<Vec4f>& entries, float tf_min, float tf_max,
                    Span<const int32_t> breaks, Span<const int32_t> break_below) {
  TfView v;
  v.entries = make_span(entries);
  if (breaks.size() >= 2 && break_below.size() == entries.size()) {
    v.breaks = breaks;
    v.break_below = break_below;
  }
  v.tf_min = tf_min;
  v.scale = static_cast<float>(entries.size() - 1) / (tf_max - tf_min);
  // Below entry k (k clear, and every entry before it) the lookup blends clear entries only,
  // and at k exactly it takes entry k alone; outside the table the end entry holds.
  size_t below = 0;
  while (below < entries.size() && entries[below].w == 0.0f) ++below;
  size_t above = entries.size();
  while (above > 0 && entries[above - 1].w == 0.0f) --above;
  if (below == entries.size()) {
    v.clear_below = TfView{}.clear_above;  // no extinction anywhere: every value is clear
  } else if (below > 0) {
    v.clear_below = static_cast<float>(below - 1);
  }
  if (above < entries.size()) v.clear_above = static_cast<float>(above);
  return v;
}

TfTable prepare_tf_table(const RenderSettings& settings) {
  const auto& tf = settings.transfer_function;
  if (tf.size() < 2) {
    fail(ExitCode::usage, "transfer function: needs at least 2 entries, has {}", tf.size());
  }
  if (!(std::isfinite(settings.tf_min) && std::isfinite(settings.tf_max) &&
        settings.tf_max > settings.tf_min)) {
    fail(ExitCode::usage, "transfer function: range [{}, {}] is empty or not finite",
         settings.tf_min, settings.tf_max);
  }
  if (settings.preintegration_table_size < 2) {
    fail(ExitCode::usage, "preintegration_table_size: {} is below 2",
         settings.preintegration_table_size);
  }
  for (size_t i = 0; i < tf.size(); ++i) {
    const Vec4f& e = tf[i];
    if (!(std::isfinite(e.x) && std::isfinite(e.y) && std::isfinite(e.z) && std::isfinite(e.w))) {
      fail(ExitCode::usage, "transfer function entry {}: not finite", i);
    }
    if (e.w < 0.0f) fail(ExitCode::usage, "transfer function entry {}: negative extinction", i);
  }
  TfTable table;
  table.tf_min = settings.tf_min;
  table.tf_max = settings.tf_max;
  const size_t size = static_cast<size_t>(settings.preintegration_table_size);
  if (tf.size() <= size) {
    table.entries = tf;
    return table;
  }
  table.entries.resize(size);
  const double last_in = static_cast<double>(tf.size() - 1);
  for (size_t i = 0; i < size; ++i) {
    const double x = static_cast<double>(i) * last_in / static_cast<double>(size - 1);
    const size_t k = std::min(static_cast<size_t>(x), tf.size() - 2);
    const float w = static_cast<float>(x - static_cast<double>(k));
    table.entries[i] = tf[k] * (1.0f - w) + tf[k + 1] * w;
  }
  return table;
}

namespace {

// What a run of consecutive node-grid cells adds along a ray, shading left out: transmittance
// T, emission e (int L tau c T), and the moments of emission and of opacity in the cell index
// w along the run (w = k + v in its k-th cell, v in [0, 1]), which give the emission weighted by
// the segment's fraction u = w / n (the shading's linear blend, integrate.h).
struct CellRun {
  double trans = 1.0;
  double e[3] = {0, 0, 0};
  double e_w[3] = {0, 0, 0};
  double opacity_w = 0.0;
  double n = 0.0;  // cells
};

// a then b along the ray.
CellRun compose(const CellRun& a, const CellRun& b) {
  CellRun r;
  r.trans = a.trans * b.trans;
  for (int c = 0; c < 3; ++c) {
    r.e[c] = a.e[c] + a.trans * b.e[c];
    r.e_w[c] = a.e_w[c] + a.trans * (b.e_w[c] + a.n * b.e[c]);
  }
  r.opacity_w = a.opacity_w + a.trans * (b.opacity_w + a.n * (1.0 - b.trans));
  r.n = a.n + b.n;
  return r;
}

// One segment s0 -> s1 of length len by the exact integrator: its emission and transmittance,
// and (lit) its moments in u.
CellRun integrate_run(const RenderParams& params, float s0, float s1, float len, bool lit) {
  CellRun run;
  run.n = 1.0;
  RayAccum plain;
  integrate_segment(params, s0, s1, ShadeTerms{1.0f, 0.0f}, ShadeTerms{1.0f, 0.0f}, 0.0f, len,
                    plain);
  run.trans = plain.transmittance;
  run.e[0] = plain.color.x;
  run.e[1] = plain.color.y;
  run.e[2] = plain.color.z;
  if (lit) {
    RayAccum by_u, opacity_u;
    integrate_segment(params, s0, s1, ShadeTerms{0.0f, 0.0f}, ShadeTerms{1.0f, 0.0f}, 0.0f, len,
                      by_u);
    integrate_segment(params, s0, s1, ShadeTerms{0.0f, 0.0f}, ShadeTerms{0.0f, 1.0f}, 0.0f, len,
                      opacity_u);
    run.e_w[0] = by_u.color.x;
    run.e_w[1] = by_u.color.y;
    run.e_w[2] = by_u.color.z;
    run.opacity_w = opacity_u.color.x;
  }
  return run;
}

void store(const CellRun& run, uint64_t index, uint64_t plane, bool lit, Vec4f* out) {
  out[index] = Vec4f{float(run.e[0]), float(run.e[1]), float(run.e[2]), float(1.0 - run.trans)};
  if (lit) {
    const double inv = 1.0 / std::max(run.n, 1.0);
    out[plane + index] = Vec4f{float(run.e_w[0] * inv), float(run.e_w[1] * inv),
                               float(run.e_w[2] * inv), float(run.opacity_w * inv)};
  }
}

}  // namespace

void build_step_table(const TfView& tf, float lo, float hi, int size, float step, bool lit,
                      Vec4f* out) {
  HV_CHECK(size >= 2 && hi > lo && step > 0.0f);
  RenderParams params;  // the exact integrator alone
  params.tf = tf;
  params.preintegration = 1;
  const int n = size;
  const uint64_t plane = uint64_t(n) * uint64_t(n);
  std::vector<float> node(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) {
    node[i] = static_cast<float>(double(lo) + (double(hi) - double(lo)) * i / (n - 1));
  }
  node[n - 1] = hi;
  // Diagonal d in [0, 2n - 2]: m = d - (n - 1), back node = front node + m.
  parallel_for(0, 2 * int64_t(n) - 1, [&](int64_t d) {
    const int m = static_cast<int>(d) - (n - 1);
    if (m == 0) {
      for (int i = 0; i < n; ++i) {
        store(integrate_run(params, node[i], node[i], step, lit), uint64_t(i) * n + i, plane, lit,
              out);
      }
      return;
    }
    const int w = std::abs(m), cells = n - 1;
    const float len = step / static_cast<float>(w);
    // The cells in ray order: forward (m > 0) cell c runs node c -> c + 1; backward, run q is
    // cell cells - 1 - q from its upper node down.
    std::vector<CellRun> run(static_cast<size_t>(cells)), prefix(run.size()), suffix(run.size());
    for (int q = 0; q < cells; ++q) {
      const int c = m > 0 ? q : cells - 1 - q;
      run[q] = m > 0 ? integrate_run(params, node[c], node[c + 1], len, lit)
                     : integrate_run(params, node[c + 1], node[c], len, lit);
    }
    // Sliding windows of w runs: within blocks of w, prefix and suffix compositions; a window
    // is a block's suffix then the next block's prefix.
    for (int b0 = 0; b0 < cells; b0 += w) {
      const int b1 = std::min(b0 + w, cells);
      prefix[b0] = run[b0];
      for (int j = b0 + 1; j < b1; ++j) prefix[j] = compose(prefix[j - 1], run[j]);
      suffix[b1 - 1] = run[b1 - 1];
      for (int j = b1 - 2; j >= b0; --j) suffix[j] = compose(run[j], suffix[j + 1]);
    }
    for (int q = 0; q + w <= cells; ++q) {
      const CellRun window = q % w == 0 ? suffix[q] : compose(suffix[q], prefix[q + w - 1]);
      const int front = m > 0 ? q : cells - q;
      store(window, uint64_t(front) * n + uint64_t(front + m), plane, lit, out);
    }
  });
}

}  // namespace hv
