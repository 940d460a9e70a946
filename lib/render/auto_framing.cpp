#include "render/auto_framing.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace hv {
namespace {

constexpr size_t kMaxPoints = 2'000'000;  // a sample of the visible points is enough for a box
constexpr float kVisibleShare = 0.05f;    // of the table's largest extinction
constexpr double kTrim = 0.01;            // per axis, at each end
constexpr float kPad = 0.05f;

// Whether value v has a visible extinction in the table over [lo, hi].
struct VisibleTest {
  const std::vector<Vec4f>& table;
  float lo, hi, threshold;
  bool operator()(float v) const {
    if (!std::isfinite(v)) return false;
    const float u = hi > lo ? (v - lo) / (hi - lo) : 0.0f;
    const float x = std::clamp(u, 0.0f, 1.0f) * static_cast<float>(table.size() - 1);
    const size_t i = static_cast<size_t>(x);
    const size_t j = std::min(i + 1, table.size() - 1);
    return std::max(table[i].w, table[j].w) >= threshold;
  }
};

}  // namespace

Box3f near_body_box(const StepView& step) {
  Box3f box;
  for (const Vec3f& v : step.vertices) box.extend(v);
  return box;
}

Box3f visible_box(const StepView& step, const RenderSettings& settings) {
  const std::vector<Vec4f>& table = settings.transfer_function;
  if (table.empty()) return {};
  float largest = 0.0f;
  for (const Vec4f& e : table) largest = std::max(largest, e.w);
  if (!(largest > 0.0f)) return {};
  const VisibleTest visible{table, settings.tf_min, settings.tf_max, kVisibleShare * largest};

  // Every `stride`-th sample, so that a large step costs no more than kMaxPoints.
  uint64_t total = step.vertices.size();
  for (const AmrPatchView& p : step.patches)
    total += static_cast<uint64_t>(p.dims[0]) * p.dims[1] * p.dims[2];
  const uint64_t stride = std::max<uint64_t>(1, total / kMaxPoints);
  std::vector<float> axis[3];
  uint64_t index = 0;
  auto take = [&](const Vec3f& p) {
    for (int a = 0; a < 3; ++a) axis[a].push_back(p[a]);
  };
  for (size_t i = 0; i < step.vertices.size(); ++i, ++index)
    if (index % stride == 0 && i < step.vertex_values.size() && visible(step.vertex_values[i]))
      take(step.vertices[i]);
  for (const AmrPatchView& p : step.patches) {
    for (int k = 0; k < p.dims[2]; ++k)
      for (int j = 0; j < p.dims[1]; ++j)
        for (int i = 0; i < p.dims[0]; ++i, ++index) {
          if (index % stride != 0) continue;
          const uint64_t at = p.sample_offset + uint64_t(i) +
                              uint64_t(p.dims[0]) * (uint64_t(j) + uint64_t(p.dims[1]) * k);
          if (at >= step.amr_values.size() || !visible(step.amr_values[at])) continue;
          take(Vec3f{p.origin.x + p.spacing.x * float(i), p.origin.y + p.spacing.y * float(j),
                     p.origin.z + p.spacing.z * float(k)});
        }
  }
  if (axis[0].empty()) return {};
  Box3f box;
  Vec3f lo, hi;
  for (int a = 0; a < 3; ++a) {
    std::vector<float>& values = axis[a];
    const size_t n = values.size();
    const size_t i_lo = static_cast<size_t>(kTrim * static_cast<double>(n - 1));
    const size_t i_hi = n - 1 - i_lo;
    std::nth_element(values.begin(), values.begin() + i_lo, values.end());
    lo[a] = values[i_lo];
    std::nth_element(values.begin(), values.begin() + i_hi, values.end());
    hi[a] = values[i_hi];
  }
  const Vec3f pad = (hi - lo) * kPad;
  box.extend(lo - pad);
  box.extend(hi + pad);
  return box;
}

Box3f framing_box(Framing framing, const StepView& step, const RenderSettings& settings,
                  const Box3f& domain) {
  if (framing == Framing::visible) {
    const Box3f box = visible_box(step, settings);
    if (!box.empty() && length(box.size()) > 0.0f) return box;
  }
  if (framing != Framing::domain) {
    const Box3f box = near_body_box(step);
    if (!box.empty() && length(box.size()) > 0.0f) return box;
  }
  return domain;
}

}  // namespace hv
