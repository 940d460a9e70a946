// The sRGB transfer function (IEC 61966-2-1) and its inverse, on [0, 1] (clamped outside).
// Apart from image_output so that colour-map code links without OpenImageIO.
#pragma once

namespace hv {

float linear_to_srgb(float linear);
float srgb_to_linear(float encoded);

}  // namespace hv
