#include "image/srgb.h"

#include <cmath>

#include "core/math.h"

namespace hv {

float linear_to_srgb(float linear) {
  const float v = clamp_to(linear, 0.0f, 1.0f);
  return v <= 0.0031308f ? 12.92f * v : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

float srgb_to_linear(float encoded) {
  const float v = clamp_to(encoded, 0.0f, 1.0f);
  return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

}  // namespace hv
