#include "store/value_histogram.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"

namespace hv {

std::vector<float> volume_histogram(const StepProduct& step, size_t variable, uint32_t bins) {
  HV_CHECK(variable < step.variables.size() && bins > 0);
  const StepVariable& v = step.variables[variable];
  std::vector<double> sums(bins, 0.0);
  const double lo = v.value_min;
  const double span = static_cast<double>(v.value_max) - lo;
  const double scale = span > 0.0 ? bins / span : 0.0;
  auto add = [&](float value, double weight) {
    if (!std::isfinite(value) || !(weight > 0.0)) return;
    const double x = (static_cast<double>(value) - lo) * scale;
    sums[x <= 0.0 ? 0u : std::min<uint32_t>(static_cast<uint32_t>(x), bins - 1)] += weight;
  };
  // Near-body vertices: a quarter of each tetrahedron's volume to each of its corners.
  size_t offset = 0;
  std::vector<double> vertex_volume;
  for (const StepBlock& block : step.blocks) {
    vertex_volume.assign(block.positions.size(), 0.0);
    for (const Tet& t : block.tets) {
      const Vec3d a(block.positions[t.v[0]]), b(block.positions[t.v[1]]),
          c(block.positions[t.v[2]]), d(block.positions[t.v[3]]);
      const double quarter = std::fabs(dot(cross(b - a, c - a), d - a)) / 24.0;
      for (int k = 0; k < 4; ++k) vertex_volume[static_cast<size_t>(t.v[k])] += quarter;
    }
    for (size_t i = 0; i < block.positions.size() && offset + i < v.vertex_values.size(); ++i)
      add(v.vertex_values[offset + i], vertex_volume[i]);
    offset += block.positions.size();
  }
  // AMR samples: the cell volume of their patch.
  for (const AmrPatchView& p : v.patches) {
    const double cell = double(p.spacing.x) * double(p.spacing.y) * double(p.spacing.z);
    const uint64_t count = uint64_t(p.dims[0]) * uint64_t(p.dims[1]) * uint64_t(p.dims[2]);
    for (uint64_t i = 0; i < count && p.sample_offset + i < v.amr_values.size(); ++i)
      add(v.amr_values[p.sample_offset + i], cell);
  }
  std::vector<float> weights(bins);
  for (uint32_t i = 0; i < bins; ++i) weights[i] = static_cast<float>(sums[i]);
  return weights;
}

std::optional<std::pair<float, float>> histogram_quantiles(
    const std::vector<ValueHistogram>& histograms, double lo_fraction, double hi_fraction) {
  // Cumulative counts per histogram; the quantile is found by bisection on the value, the
  // mass below a value being the sum over the histograms (their ranges differ per step).
  struct Cumulative {
    const ValueHistogram* h;
    std::vector<double> below;  // below[i]: weight in bins 0..i-1
  };
  std::vector<Cumulative> parts;
  double total = 0.0;
  float lo = std::numeric_limits<float>::max(), hi = std::numeric_limits<float>::lowest();
  for (const ValueHistogram& h : histograms) {
    if (h.empty()) continue;
    Cumulative c{&h, std::vector<double>(h.weights.size() + 1, 0.0)};
    for (size_t i = 0; i < h.weights.size(); ++i)
      c.below[i + 1] = c.below[i] + std::max(0.0f, h.weights[i]);
    if (c.below.back() == 0.0) continue;
    total += c.below.back();
    lo = std::min(lo, h.lo);
    hi = std::max(hi, h.hi);
    parts.push_back(std::move(c));
  }
  if (parts.empty() || total <= 0.0) return std::nullopt;

  auto mass_below = [&](double v) {
    double mass = 0.0;
    for (const Cumulative& c : parts) {
      const double span = static_cast<double>(c.h->hi) - c.h->lo;
      const size_t bins = c.h->weights.size();
      if (span <= 0.0) {  // a constant step: all of it at lo
        mass += v >= c.h->lo ? c.below.back() : 0.0;
        continue;
      }
      const double x = (v - c.h->lo) / span * static_cast<double>(bins);
      if (x <= 0.0) continue;
      if (x >= static_cast<double>(bins)) {
        mass += c.below.back();
        continue;
      }
      const size_t bin = static_cast<size_t>(x);
      mass += c.below[bin] + (x - static_cast<double>(bin)) * (c.below[bin + 1] - c.below[bin]);
    }
    return mass;
  };
  auto quantile = [&](double fraction) {
    const double target = std::clamp(fraction, 0.0, 1.0) * total;
    double a = lo, b = hi;
    for (int i = 0; i < 80 && b > a; ++i) {
      const double mid = 0.5 * (a + b);
      if (mass_below(mid) < target) {
        a = mid;
      } else {
        b = mid;
      }
    }
    return static_cast<float>(0.5 * (a + b));
  };
  return std::make_pair(quantile(lo_fraction), quantile(hi_fraction));
}

}  // namespace hv
