#include "render/preintegration.h"

#include <cmath>

#include "core/error.h"

namespace hv {

TfView make_tf_view(const std::vector<Vec4f>& entries, float tf_min, float tf_max) {
  TfView v;
  v.entries = make_span(entries);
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

}  // namespace hv
