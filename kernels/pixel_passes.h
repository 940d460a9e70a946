// What a backend launches over the pixels of a frame: small structs of the frame's parameters
// and output pointers whose call operator does one pixel, the same on the CPU pool and in a CUDA
// grid (lib/render/frame_driver.h runs them through either launcher). The method and the AMR
// storage are template parameters, chosen once per frame by the driver.
//
//   WholePixel<M, S>      the whole method for one pixel (every method; multi-pass peels in a
//                         loop per ray)
//   PeelBegin / Peel / PeelEnd<S>  multi-pass one layer at a time over all pixels (the paper's
//                         structure): Begin, then Peel until no ray peels, then End
#pragma once

#include <cstdint>

#include "core/hostdev.h"
#include "core/math.h"
#include "kernels/multi_pass.h"
#include "kernels/reference.h"
#include "kernels/render_params.h"
#include "kernels/single_pass.h"

namespace hv {

// The pixels of a frame: premultiplied linear RGBA and view depth, row-major.
struct PixelOutput {
  Vec4f* rgba = nullptr;
  float* depth = nullptr;
};

template <Method M, AmrStorage S>
struct WholePixel {
  RenderParams params;
  PixelOutput out;
  HV_HOST_DEVICE void operator()(int px, int py, int64_t i, PixelStats& stats) const {
    if constexpr (M == Method::single_pass) {
      single_pass_pixel<S>(params, px, py, out.rgba[i], out.depth[i], stats);
    } else if constexpr (M == Method::multi_pass) {
      multi_pass_pixel<S>(params, px, py, out.rgba[i], out.depth[i], stats);
    } else {
      reference_pixel<S>(params, px, py, out.rgba[i], out.depth[i], stats);
    }
  }
};

template <AmrStorage S>
struct PeelBegin {
  RenderParams params;
  MultiPassRay* rays;
  HV_HOST_DEVICE void operator()(int px, int py, int64_t i) const {
    multi_pass_begin<S>(params, px, py, rays[i]);
  }
};

// Returns true when the pixel's ray peeled a layer (another pass is needed).
template <AmrStorage S>
struct Peel {
  RenderParams params;
  MultiPassRay* rays;
  HV_HOST_DEVICE bool operator()(int px, int py, int64_t i) const {
    return multi_pass_peel<S>(params, px, py, rays[i]);
  }
};

template <AmrStorage S>
struct PeelEnd {
  RenderParams params;
  MultiPassRay* rays;
  PixelOutput out;
  HV_HOST_DEVICE void operator()(int px, int py, int64_t i, PixelStats& stats) const {
    multi_pass_end<S>(params, px, py, rays[i], out.rgba[i], out.depth[i]);
    stats = rays[i].stats;
  }
};

}  // namespace hv
