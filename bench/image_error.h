// What the benchmark drivers share to compare images and summarise timings.
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "image/srgb.h"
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

// The share of pixels that differ visibly (bench/speed_accuracy_images.py's measure): composited
// over black and sRGB-encoded as a PNG frame is, a pixel's R, G, B or alpha differs by more than
// one 8-bit level. Non-finite values count as 1 (as there).
inline double visible_share(const FrameImage& a, const FrameImage& b) {
  auto shown = [](float v, bool colour) {
    v = std::isfinite(v) ? std::clamp(v, 0.0f, 1.0f) : 1.0f;
    return colour ? linear_to_srgb(v) : v;
  };
  size_t visible = 0;
  for (size_t i = 0; i < a.rgba.size(); ++i) {
    const float pa[4] = {a.rgba[i].x, a.rgba[i].y, a.rgba[i].z, a.rgba[i].w};
    const float pb[4] = {b.rgba[i].x, b.rgba[i].y, b.rgba[i].z, b.rgba[i].w};
    float diff = 0.0f;
    for (int c = 0; c < 4; ++c)
      diff = std::max(diff, std::fabs(shown(pa[c], c < 3) - shown(pb[c], c < 3)));
    if (diff > 1.0f / 255.0f) ++visible;
  }
  return double(visible) / double(std::max<size_t>(a.rgba.size(), 1));
}

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace hv::bench
