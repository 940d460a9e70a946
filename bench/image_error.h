// What the benchmark drivers share to compare images and summarise timings.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "render/renderer.h"

namespace hv::bench {

// Mean squared error over every channel of premultiplied linear RGBA (images of one size).
inline double mse(const FrameImage& a, const FrameImage& b) {
  double sum = 0;
  for (size_t i = 0; i < a.rgba.size(); ++i) {
    const Vec4f d = a.rgba[i] - b.rgba[i];
    sum += double(d.x) * d.x + double(d.y) * d.y + double(d.z) * d.z + double(d.w) * d.w;
  }
  return sum / (4.0 * static_cast<double>(std::max<size_t>(a.rgba.size(), 1)));
}

// Peak signal-to-noise ratio for values in [0, 1]; 999 for identical images.
inline double psnr(double mse) {
  return mse > 0 ? 10.0 * std::log10(1.0 / mse) : 999.0;
}

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace hv::bench
